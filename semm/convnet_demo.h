// A small conv net trained with Adam on the OpenCL device: the main job until the full model
// lands, the end-to-end test, and a smoke test of a new device.
#pragma once
#include <cstdint>
#include <vector>

namespace semm {

struct ConvnetDemoResult {
  std::vector<float> losses;   // one per step
  std::vector<float> weights;  // every parameter, flattened, after training
};

// Student conv net (3x3 conv + lrelu, 3x3 stride-2 conv + lrelu, bilinear x2, 1x1 conv) fits a
// fixed random teacher on RNG images; deterministic for a seed.
ConvnetDemoResult train_convnet_demo(int steps, uint64_t seed, int batch = 4, int size = 32, bool verbose = false);

}  // namespace semm
