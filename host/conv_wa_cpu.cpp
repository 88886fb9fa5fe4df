// Stride-1 3x3 convolutions of small planes (forward and input gradient) as a GEMM with the
// weights read in place (cl/conv_wa_cpu.cl): im2col of the input, then one launch.
#include <atomic>
#include <cstdlib>
#include <string>

#include "host/conv_raw.h"

namespace semm {
namespace detail {

namespace {
// SEMM_CONV_WA=0: never (A/B runs); set_conv_wa(2): every plane of a multiple of 16 pixels (tests).
std::atomic<int>& wa_mode() {
  static std::atomic<int> mode{[] {
    const char* e = std::getenv("SEMM_CONV_WA");
    return e && std::string(e) == "0" ? 0 : 1;
  }()};
  return mode;
}
// Where it runs by default (8-float devices, the only ones measured): planes of kMaxPixels
// pixels, and planes of up to kMaxSmallPixels where the batch has at most kMaxBatchPixels. In-run
// alternation against the out-channel kernels (which pack the weights per call), c512, speed
// ratios, 2-core Zen 3: 4^2 fwd batch 1 / 4 / 18 1.48 x 1.20 / 1.69 x 1.23 / 1.05 x 1.18, bwd data
// 1.49 x 1.17 / 1.67 x 1.18 / 1.15 x 1.16 (the second factor: im2col_small instead of im2col_rows);
// 8^2 batch 1 0.97-1.11 / 1.11-1.36 (fwd / bwd data), batch 2 1.14 / 1.12, batch 4 0.93 / 0.84,
// batch 18 0.84 / 0.80; 16^2 batch 1 and 4 0.45-0.54 (a plane's columns outgrow L2 across the
// row blocks). The results are the same bit for bit (test_fast_kernels), so the choice may depend
// on the batch.
constexpr int kMaxPixels = 16, kMaxSmallPixels = 64, kMaxBatchPixels = 128;
// Register block: kRows out channels x 16 pixels (12 of the 16 ymm registers at 8 floats).
constexpr int kRows = 6;
// im2col_small: in channels per work-item
constexpr int kIm2colChannels = 16;
size_t ceil_div(size_t a, size_t b) { return (a + b - 1) / b; }
}  // namespace

int set_conv_wa(int mode) { return wa_mode().exchange(mode); }

bool conv3x3_wa(int N, int Q, int H, int W, int pad, int M, cl_mem x, cl_mem w, int flip, cl_mem out) {
  const int mode = wa_mode().load();
  auto& rt = Runtime::get();
  const ConvDesc d = make_conv_desc(N, Q, H, W, M, 3, 3, 1, pad);
  const int P = d.OH * d.OW;
  const bool fits = P <= kMaxPixels || (P <= kMaxSmallPixels && long(N) * P <= kMaxBatchPixels);
  if (mode == 0 || P % 16 != 0 || (mode == 1 && (!fits || rt.simd() != 8))) return false;
  BufferPtr col = rt.alloc(size_t(N) * Q * 9 * P * sizeof(float));
  const std::string opts =
      "-DRM=" + std::to_string(kRows) + " -DP=" + std::to_string(P) + " -DFLIP=" + std::to_string(flip);
  const std::string io = " -DP=" + std::to_string(P) + " -DIH=" + std::to_string(H) + " -DIW=" + std::to_string(W) +
                         " -DPAD=" + std::to_string(pad);
  launch(rt.kernel("conv_wa_cpu", "im2col_small", io), {ceil_div(Q, kIm2colChannels), size_t(N)}, {1, 1}, Q,
         kIm2colChannels, x, col->mem());
  rt.set_profile_tag([&] {
    return "N" + std::to_string(N) + " " + std::to_string(Q) + "->" + std::to_string(M) + " " + std::to_string(d.OH) +
           "x" + std::to_string(d.OW) + (flip ? " bwd_data" : "") +
           " gflop=" + std::to_string(2e-9 * 9 * N * Q * M * P);
  });
  launch(rt.kernel("conv_wa_cpu", "conv3x3_wa", opts), {ceil_div(M, kRows), size_t(N) * (P / 16)}, {1, 1}, M, Q,
         col->mem(), w, out);
  return true;
}

}  // namespace detail
}  // namespace semm
