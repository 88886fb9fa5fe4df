// The main job until the SEMM model lands: trains a small conv net with Adam on the OpenCL
// device (SEMM_DEVICE picks it) and prints the loss going down.
#include <cstdio>
#include <cstdlib>
#include <string>

#include "host/runtime.h"
#include "semm/convnet_demo.h"

int main(int argc, char** argv) {
  int steps = 60;
  unsigned long long seed = 1;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--steps" && i + 1 < argc) steps = std::atoi(argv[++i]);
    else if (a == "--seed" && i + 1 < argc) seed = std::strtoull(argv[++i], nullptr, 10);
    else {
      std::printf("usage: train-convnet [--steps N] [--seed S]   (device: SEMM_DEVICE=<platform>:<device>|name)\n");
      return a == "--help" || a == "-h" ? 0 : 2;
    }
  }
  try {
    auto& rt = semm::Runtime::get();
    std::printf("training a conv net with Adam on %s\n", rt.info().name.c_str());
    auto r = semm::train_convnet_demo(steps, seed, 4, 32, true);
    auto mem = rt.memory();
    std::printf("loss %.6f -> %.6f over %d steps; peak device memory %.1f MiB\n", r.losses.front(), r.losses.back(),
                steps, double(mem.peak_in_use) / (1 << 20));
    return r.losses.back() < r.losses.front() ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "train-convnet: %s\n", e.what());
    return 1;
  }
}
