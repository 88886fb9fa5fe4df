// 3x3 convolutions onto small planes (the forward at stride 1 or 2, the stride-1 input gradient)
// as a GEMM with the weights read in place (cl/conv_wa_cpu.cl): im2col of the input, one launch.
#include <atomic>
#include <cstdlib>
#include <string>

#include "host/conv_raw.h"

namespace semm {
namespace detail {

namespace {
// SEMM_CONV_WA=0: never (A/B runs); set_conv_wa(2): every plane of a multiple of 16 pixels (tests).
std::atomic<int>& wa_mode() {
  static std::atomic<int> mode{env_switch("SEMM_CONV_WA")};
  return mode;
}
// Where it runs by default on 8-float devices (16 floats: below): planes of kMaxPixels
// pixels, and planes of up to kMaxSmallPixels where the batch has at most kMaxBatchPixels and there
// are at least kMinSmallQ in channels (weights large enough that packing them costs). In-run
// alternation against the out-channel kernels (which pack the weights per call), c512, speed
// ratios, 2-core Zen 3: 4^2 fwd batch 1 / 4 / 18 1.48 x 1.20 / 1.69 x 1.23 / 1.05 x 1.18, bwd data
// 1.49 x 1.17 / 1.67 x 1.18 / 1.15 x 1.16 (the second factor: im2col_small instead of im2col_rows);
// 8^2 batch 1 0.97-1.11 / 1.11-1.36 (fwd / bwd data), batch 2 1.14 / 1.12, batch 4 0.93 / 0.84,
// batch 18 0.84 / 0.80; 16^2 batch 1 and 4 0.45-0.54 (a plane's columns outgrow L2 across the
// row blocks); stride 2 from 9^2 to 4^2 batch 1 / 4 / 18 2.60 / 1.52 / 1.42, from 17^2 to 8^2
// (256 -> 512 channels) batch 1 1.13, batch 4 1.06. At 128 channels, batch 1, 8^2 (bench_model's
// encoder, serialised profile): 0.82 + 0.09 ms (im2col) vs the direct kernel's 0.79, stride 2 from
// 128 to 256 1.21 + 0.1 vs 0.90 + 0.35 (packing), so not there. The results are the same bit for
// bit (test_fast_kernels), so the choice may depend on the batch and the channels.
// At 16 floats (2-core AVX-512 Xeon, 12 rows, against the out-channel kernels): c512 4^2 fwd
// batch 1 / 4 / 18 1.52 / 1.50 / 1.12, input gradient batch 4 1.18 (6 rows), stride 2 from 9^2 batch 4
// 1.54; 8^2 fwd / input gradient batch 1 0.97 / 0.91, batch 2 0.69 / 0.67, stride 2 from 17^2 (256
// -> 512) batch 1 / 2 0.99 / 0.67: so 16-pixel work-items only onto planes of kMaxPixels there
// (8 x 8 planes: whole-plane work-items, below).
constexpr int kMaxPixels = 16, kMaxSmallPixels = 64, kMaxBatchPixels = 128, kMinSmallQ = 256;
// Register block: kRows out channels x 16 pixels (12 of the 16 ymm registers at 8 floats). Against
// 6 (c512 4^2, batch 1 / 4 / 18, speed ratios): 3 0.92 / 0.82 / 0.82, 4 1.02 / 0.95 / 0.96, 5 0.93 /
// 0.94 / 1.02.
constexpr int kRows = 6;
// At 16 floats (2-core AVX-512 Xeon, 32 zmm registers; c512 4^2 fwd batch 1 / 18, input gradient
// batch 1 / 4, stride 2 from 9^2 batch 4, against 6): 12 rows 1.09 / 1.13, 1.22 / 1.24, 1.16; 14 rows
// 1.02 / 1.25, 1.19 / 1.34, 1.13; 20 rows 1.02 / 1.00, 1.29 / 1.27, 1.02.
constexpr int kRows16 = 12;
// The input gradient's weights prefetched kPrefetchQ16 in channels ahead at 16 floats (same Xeon,
// c512 4^2 batch 1 / 4 / 18, against none): 1 1.05 / 1.07 / 1.04, 2 1.13 / 1.14 / 1.14, 4 1.07 /
// 1.15 / 1.17; 3 and 8 against 2 0.98-1.02. Not measured at 8 floats, so not there.
constexpr int kPrefetchQ16 = 2;
// 8 x 8 planes at 16 floats: a work-item takes the whole plane (4 vectors) x kWholeRows16 out
// channels (24 zmm accumulators), where 12 x 16 pixels lost to the out-channel kernels (0.67-0.97).
// Against them (speed ratios): c512 fwd batch 1 / 2 / 4 1.31-1.38 / 1.11 / 1.02, input gradient
// batch 1 / 2 / 4 1.25 / 0.99 / 0.88, stride 2 from 17^2 (256 -> 512) batch 1 1.33, c256 fwd batch 1
// / 2 1.24 / 1.16, c128 1.01-1.13; 16^2 0.50. 7 rows 0.73-1.09, 2 vectors x 6 / 8 / 10 rows
// 0.90-1.15 / 0.89-0.92 / 0.97-1.09, 4 vectors x 4 rows 1.12-1.24. So from 256 in channels, the
// forward at batch 1-2 and the input gradient at batch 1.
constexpr int kWholePixels16 = 64, kWholeRows16 = 6, kMaxBatchPixelsFlip16 = 64;
// im2col_small: in channels per work-item (against 16, same cases: 4 0.96-1.00, 64 0.99-1.06, 512
// 0.90-1.03)
constexpr int kIm2colChannels = 16;
}  // namespace

int set_conv_wa(int mode) { return wa_mode().exchange(mode); }

namespace {
// out (N, M, OH, OW) = the 3x3 convolution of x (N, Q, H, W; zero pad 0 or 1, stride 1 or 2) with w
// (M, Q, 3, 3), or flip: with w (Q, M, 3, 3) transposed and rotated (stride 1: an input gradient)
bool conv3x3_wa(int N, int Q, int H, int W, int pad, int stride, int M, cl_mem x, cl_mem w, int flip, cl_mem out) {
  const int mode = wa_mode().load();
  auto& rt = Runtime::get();
  const ConvDesc d = make_conv_desc(N, Q, H, W, M, 3, 3, stride, pad);
  const int P = d.OH * d.OW;
  const bool wide = rt.simd() == 16;
  // 16 floats: whole 8 x 8 planes per work-item (kWholeRows16 rows x 4 vectors), or 16 pixels
  const bool whole = wide && P % kWholePixels16 == 0;
  const long batch_max = wide && flip ? kMaxBatchPixelsFlip16 : kMaxBatchPixels;
  const bool small =
      P <= kMaxSmallPixels && long(N) * P <= batch_max && Q >= kMinSmallQ && (!wide || P == kWholePixels16);
  const bool fits = P <= kMaxPixels || small;
  if (mode == 0 || P % 16 != 0 || (mode == 1 && (!fits || (rt.simd() != 8 && !wide)))) return false;
  const int rows = whole ? kWholeRows16 : wide ? kRows16 : kRows, vb = whole ? kWholePixels16 / 16 : 1;
  BufferPtr col = rt.alloc(size_t(N) * Q * 9 * P * sizeof(float));
  // one build of the file for both kernels of the layer
  const std::string opts = "-DRM=" + std::to_string(rows) + " -DP=" + std::to_string(P) +
                           " -DFLIP=" + std::to_string(flip) + " -DIH=" + std::to_string(H) +
                           " -DIW=" + std::to_string(W) + " -DPAD=" + std::to_string(pad) +
                           " -DOWC=" + std::to_string(d.OW) + " -DS=" + std::to_string(stride) +
                           " -DVB=" + std::to_string(vb) +
                           (wide && flip ? " -DPFQ=" + std::to_string(kPrefetchQ16) : "");
  launch(rt.kernel("conv_wa_cpu", "im2col_small", opts), {ceil_div(Q, kIm2colChannels), size_t(N)}, {1, 1}, Q,
         kIm2colChannels, x, col->mem());
  rt.set_profile_tag([&] {
    return "N" + std::to_string(N) + " " + std::to_string(Q) + "->" + std::to_string(M) + " " + std::to_string(d.OH) +
           "x" + std::to_string(d.OW) + (flip ? " bwd_data" : stride == 2 ? " s2" : "") +
           " gflop=" + std::to_string(2e-9 * 9 * N * Q * M * P);
  });
  launch(rt.kernel("conv_wa_cpu", "conv3x3_wa", opts), {ceil_div(M, rows), size_t(N) * (P / (16 * vb))}, {1, 1}, M, Q,
         col->mem(), w, out);
  return true;
}
bool is_3x3(const ConvDesc& d) {
  return d.kh == 3 && d.kw == 3 && (d.pad == 0 || d.pad == 1) && d.N > 0 && d.C > 0 && d.O > 0 && d.OH > 0 && d.OW > 0;
}
}  // namespace

bool conv3x3_wa_forward(const ConvDesc& d, cl_mem x, cl_mem w, cl_mem y) {
  return is_3x3(d) && (d.stride == 1 || d.stride == 2) &&
         conv3x3_wa(d.N, d.C, d.H, d.W, d.pad, d.stride, d.O, x, w, 0, y);
}
// The adjoint of a stride-1 convolution with pad p: gy bordered by 2 - p, the weight flipped.
bool conv3x3_wa_backward_data(const ConvDesc& d, cl_mem gy, cl_mem w, cl_mem gx) {
  return is_3x3(d) && d.stride == 1 && conv3x3_wa(d.N, d.O, d.OH, d.OW, 2 - d.pad, 1, d.C, gy, w, 1, gx);
}

}  // namespace detail
}  // namespace semm
