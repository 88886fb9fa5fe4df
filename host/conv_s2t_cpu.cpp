// The input gradient of a stride-2, pad-0 3x3 convolution with pixels in the lanes
// (cl/conv_s2t_cpu.cl): the four parity phases of gx as stride-1 convolutions of the
// zero-bordered gy, both column phases of a row in one work-item. And onto small gy planes from
// 128 channels (4 x 4 in SEMM), GEMM + col2im with one GEMM over all images.
#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <string>

#include "host/conv_raw.h"
#include "host/gemm.h"

namespace semm {
namespace detail {

namespace {
// SEMM_CONV_S2T=0: never (A/B runs); set_conv_s2t(2): every pad-0 case (tests).
std::atomic<int>& s2t_mode() {
  static std::atomic<int> mode{env_switch("SEMM_CONV_S2T")};
  return mode;
}
// Where it runs by default: gradients of at most kMaxC channels on rows of at least kMinW
// pixels. In-run alternation against the out-channel kernel (conv3x3t_s2_oc), speed ratios,
// 2-core Zen 3 (AVX2): c32 -> 64 from 257^2 1.25-1.29 (batch 4), 1.20-1.54 (batch 18); c64 ->
// 128 from 129^2 1.07-1.20 (batch 4), 1.19-1.25 (batch 18); c32 -> 64 from 65^2 0.99-1.03; c64
// -> 128 from 33^2 0.86-0.88 and c64 17^2 0.84-0.86 (a 1-pixel last segment per row). Against
// GEMM + col2im from 128 channels it lost: c128 -> 256 65^2 0.66-0.70, c256 -> 512 33^2 0.50-0.51,
// c512 17^2 0.49-0.56 (more weights per work-item than L1 holds, short rows).
constexpr int kMaxC = 64, kMinW = 96;
// Register block: kPixels j per vector (2 kPixels pixels of gx) x out channels. At 8 floats 16 x
// 3 (12 ymm accumulators) against the out-channel kernel, c32 257^2 / c64 129^2 batch 4: 1.21-1.31;
// 16 x 2 0.95-1.08, 8 x 4 1.00-1.03, 8 x 6 0.86-0.90 (spills). Segments of a row in one
// work-item: a whole row beat 1 (0.71-0.90 of it) and 3 (0.91-0.96). At 16 floats 16 x 12 (24 of
// 32 zmm registers; 2-core AVX-512 Xeon, c32 257^2 batch 4, c64 129^2 batch 4 / 18, against 12:
// 6 0.88-0.90, 8 1.01-1.05, 14 0.90-1.06); there c128 -> 256 65^2 runs as fast as GEMM + col2im
// (1.01 / 1.00 at batch 4 / 18). Not taken at 16 floats: there conv3x3t_s2_oc with 12-pixel
// tiles is faster (speed ratios, batch 1 / 4 / 18: c32 257^2 1.22 / 1.09 / 1.08, c64 129^2 1.41 /
// 1.33 / 1.22, c32 129^2 batch 4 1.17; c64 65^2 0.99).
constexpr int kPixels = 16, kBlock8 = 3, kBlock16 = 12;
}  // namespace

int set_conv_s2t(int mode) { return s2t_mode().exchange(mode); }

bool conv3x3t_s2_px(const ConvDesc& d, cl_mem gy, cl_mem w, cl_mem gx) {
  auto& rt = Runtime::get();
  const int mode = s2t_mode().load();
  if (mode == 0 || d.pad != 0 || (mode == 1 && (rt.simd() == 16 || d.C > kMaxC || d.W < kMinW))) return false;
  const int pv = kPixels, ro = rt.simd() == 8 ? kBlock8 : kBlock16;
  // gy bordered by 1 (its slack, at least seg() + 16 >= 2 pv floats, covers the over-reads)
  const int SW = d.OW + 2, XS = conv3x3_bordered_stride(d.OH, d.OW);
  const std::string opts = "-DPV=" + std::to_string(pv) + " -DRO=" + std::to_string(ro) + " -DSW=" + std::to_string(SW);
  BufferPtr gyb = conv3x3_bordered_copy(d.N * d.O, d.OH, d.OW, 1, d.OH, d.OW, gy);
  const size_t CB = ceil_div(size_t(d.C), ro);
  BufferPtr wpk = rt.alloc(CB * d.O * 9 * ro * sizeof(float));
  launch(rt.kernel("conv_s2t_cpu", "pack_w_s2t", opts), {CB, size_t(d.O)}, {1, 1}, d.C, d.O, w, wpk->mem());
  rt.set_profile_tag([&] {
    return "N" + std::to_string(d.N) + " " + std::to_string(d.O) + "->" + std::to_string(d.C) + " " +
           std::to_string(d.H) + "x" + std::to_string(d.W) + " bwd_data s2 gflop=" +
           std::to_string(2e-9 * 9 * d.N * d.C * d.O * d.OH * d.OW);
  });
  launch(rt.kernel("conv_s2t_cpu", "conv3x3t_s2_px", opts), {CB, size_t(d.H), size_t(d.N)}, {1, 1, 1}, d.C, d.O, d.H,
         d.W, XS, gyb->mem(), wpk->mem(), gx);
  return true;
}

namespace {
std::atomic<int>& small_mode() {
  static std::atomic<int> mode{env_switch("SEMM_CONV_S2T_SMALL")};
  return mode;
}
// Small gy planes (at most kSmallMaxP pixels) from kSmallMinC channels: one GEMM over all images
// instead of one per image of 16 columns, which read the whole weight (9.4 MB at 512 channels)
// per image. In-run alternation against that (2-core AVX-512 Xeon, speed ratios), c512 9^2
// batch 1 / 4 / 18: 1.16 / 1.41 / 1.87 (1.13 / 1.19 / 1.83 with the GEMM's K chunks). Onto 17^2
// (gy 8^2, 64 columns an image) batch 2 / 4 1.08 / 1.17 but 18 0.88-0.95, 33^2 0.96-0.99: not
// there (a choice by batch size would give results that depend on it). 16-float devices only: on
// a 2-core Zen 3 (8 floats, K in chunks) c512 9^2 batch 4 read 1.06-1.15x, batch 18 0.88-0.95x.
constexpr int kSmallMaxP = 16, kSmallMinC = 128;
// Image groups: at most kGroupCols columns (at least one image) and kGroupBytes of columns.
constexpr size_t kGroupCols = 4096, kGroupBytes = size_t(64) << 20;
}  // namespace

int set_conv_s2t_small(int mode) { return small_mode().exchange(mode); }

bool conv3x3t_s2_small(const ConvDesc& d, cl_mem gy, cl_mem w, cl_mem gx) {
  const int mode = small_mode().load();
  const int P = d.OH * d.OW, K9 = d.C * 9, NP = d.N * P;
  auto& rt = Runtime::get();
  if (mode == 0 || d.kh != 3 || d.kw != 3 || d.stride != 2 ||
      (mode == 1 && (rt.simd() != 16 || d.C < kSmallMinC || P > kSmallMaxP)))
    return false;
  BufferPtr g2 = rt.alloc(size_t(d.O) * NP * sizeof(float));  // gy channel-major, (O, N P)
  launch(rt.kernel("conv", "gather_channels"), {size_t(d.O), size_t(d.N)}, {1, 1}, d.O, P, d.N, gy, g2->mem());
  const size_t per_image = size_t(K9) * P * sizeof(float);
  const int G = int(std::max<size_t>(1, std::min({size_t(d.N), kGroupBytes / per_image, kGroupCols / P})));
  BufferPtr col = rt.alloc(size_t(K9) * G * P * sizeof(float));
  for (int n0 = 0; n0 < d.N; n0 += G) {
    const int gs = std::min(G, d.N - n0);
    GemmDesc g;  // col (9C, gs P) = W^T (9C, O) x gy columns n0 P .. (n0 + gs) P
    g.ta = true, g.M = K9, g.N = gs * P, g.K = d.O, g.lda = K9, g.ldb = NP, g.ldc = gs * P, g.offB = long(n0) * P;
    g.whole_k = true;  // the same sums at any batch size
    gemm_cpu(g, w, g2->mem(), col->mem());
    col2im(d, col->mem(), n0, gs, gx, true);
  }
  return true;
}

}  // namespace detail
}  // namespace semm
