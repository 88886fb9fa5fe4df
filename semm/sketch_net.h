// The sketch-simplification network the original uses for wrinkle-line extraction (spec §10.3:
// Simo-Serra et al.'s MSE model, 44,387,249 parameters), on our OpenCL layers. Its weights are
// not distributed with SEMM; a user with model_mse.pth converts it with tools/convert_sketch.py.
// Without weights, preprocess/line_extract.h is the extractor.
#pragma once
#include <opencv2/core.hpp>

#include <string>
#include <vector>

#include "semm/config.h"
#include "semm/layers.h"

namespace semm {

struct SketchLayer {
  int index;  // position in the original nn.Sequential (parameter names "<index>.weight")
  bool transposed;
  int in, out, k, stride, pad;
};

// width_div divides every hidden width (1 = the original; larger values give small test nets).
std::vector<SketchLayer> sketch_layers(int width_div = 1);
std::vector<ParamSpec> sketch_param_specs(int width_div = 1);

class SketchNet {
 public:
  SketchNet(ParamMap params, int width_div = 1);
  // Loads converted weights; validates every name and shape (all problems listed, file named).
  static SketchNet load(const std::string& path);
  // (B, 1, H, W) normalised pencil image -> (B, 1, H, W) in (0, 1); H, W multiples of 8.
  Tensor forward(const Tensor& t) const;
  // The whole dpmap2seg of §10.3 on a decoded displacement map: pencil image, NL-means,
  // normalisation, replication pad to a multiple of 8, the network, threshold 0.5. 255 = line.
  cv::Mat extract_lines(const cv::Mat& x) const;
  const ParamMap& params() const { return params_; }

 private:
  ParamMap params_;
  std::vector<SketchLayer> layers_;
};

}  // namespace semm
