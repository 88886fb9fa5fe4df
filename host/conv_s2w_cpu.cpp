// The weight gradient of a stride-2, pad-0 3x3 convolution with out channels in the lanes
// (cl/conv_s2w_cpu.cl): gy made channels-last, then per chunk of output rows a GEMM-shaped sum
// over its pixels, the chunks' partial sums added at the end.
#include <algorithm>
#include <atomic>
#include <string>

#include "host/conv_raw.h"

namespace semm {
namespace detail {

namespace {
// SEMM_CONV_S2W=0: never (A/B runs); set_conv_s2w(2): every pad-0 case at 16 floats (tests).
std::atomic<int>& s2w_mode() {
  static std::atomic<int> mode{env_switch("SEMM_CONV_S2W")};
  return mode;
}
// Where it runs by default (16 floats): at most kMaxC in channels onto planes of at least
// kMinPixels. Register block: 2 float16 vectors of out channels x 9 taps (18 zmm accumulators). In-run alternation against conv3x3_bwd_w on the
// phase split, speed ratios (2-core AVX-512 Xeon), batch 1 / 4 / 18: c32 -> 64 from 257^2 1.49 /
// 1.28-1.40 / 1.23-1.34, c64 -> 128 from 129^2 - / 1.31-1.39 / 1.24-1.26, c128 -> 256 from 65^2
// 1.39-1.44 / 1.24-1.28 / 1.22-1.23; c256 -> 512 from 33^2 0.97-0.98 (there the small-plane GEMM),
// from 65^2 0.81.
constexpr int kMaxC = 128, kMinPixels = 1024, kVO = 2;
// Chunks of output rows of about kChunkPixels pixels (one image's rows each), more rows where
// the partial sums (chunks x O x C x 9 floats) would pass kMaxPartialBytes. 512 / 2048 / 4096
// pixels against 1024: 0.92-1.00 / 0.99-1.00 / 0.58-1.04 (a 4096-pixel chunk of gy outgrows L2).
constexpr long kChunkPixels = 1024;
constexpr size_t kMaxPartialBytes = size_t(32) << 20;
// gy goes channels-last for groups of images of at most this many bytes (at least one image), so
// the copy stays small (c32 -> 64 from 257^2, batch 18: 16 MB, not 75); 0.98-1.08 of the whole batch's speed.
constexpr size_t kGroupBytes = size_t(16) << 20;
}  // namespace

int set_conv_s2w(int mode) { return s2w_mode().exchange(mode); }

bool conv3x3_s2_weight_grad_oc(const ConvDesc& d, cl_mem x, cl_mem gy, cl_mem gw) {
  auto& rt = Runtime::get();
  const int mode = s2w_mode().load();
  if (mode == 0 || rt.simd() != 16 || d.pad != 0 || d.stride != 2 || d.kh != 3 || d.kw != 3) return false;
  if (mode == 1 && (d.C > kMaxC || long(d.OH) * d.OW < kMinPixels)) return false;
  const int OP = int(ceil_div(size_t(d.O), 16 * kVO) * 16 * kVO), OB = OP / (16 * kVO);
  const size_t len = size_t(d.O) * d.C * 9;
  int rpc = int(std::min<long>(d.OH, std::max<long>(1, kChunkPixels / d.OW)));
  while (rpc < d.OH && size_t(d.N) * ceil_div(size_t(d.OH), size_t(rpc)) * len * sizeof(float) > kMaxPartialBytes)
    rpc = std::min(d.OH, 2 * rpc);
  const int cpi = int(ceil_div(size_t(d.OH), size_t(rpc))), nchunks = d.N * cpi;
  // gy channels-last (OP channels, 0 past O), kGroupBytes of it at a time: 16 x 16 transposes,
  // c32 -> 64 257^2 batch 18 12.0 ms per call against 16.2 for to_channels_last's 8 x 8
  const size_t P = size_t(d.OH) * d.OW;
  const int ng = int(std::max<size_t>(1, std::min<size_t>(d.N, kGroupBytes / (P * OP * sizeof(float)))));
  BufferPtr gyT = rt.alloc(size_t(ng) * P * OP * sizeof(float));
  BufferPtr part = nchunks > 1 ? rt.alloc(size_t(nchunks) * len * sizeof(float)) : BufferPtr();
  const std::string opts = "-DVO=" + std::to_string(kVO);
  for (int n0 = 0; n0 < d.N; n0 += ng) {
    const int nn = std::min(ng, d.N - n0);
    launch(rt.kernel("conv_s2w_cpu", "gy_channels_last", opts), {ceil_div(P, 16), size_t(OP / 16), size_t(nn)},
           {1, 1, 1}, d.O, int(P), OP, n0, gy, gyT->mem());
    rt.set_profile_tag([&] {
      return "N" + std::to_string(d.N) + " " + std::to_string(d.C) + "->" + std::to_string(d.O) + " " +
             std::to_string(d.OH) + "x" + std::to_string(d.OW) + " s2 bwd_w gflop=" +
             std::to_string(2e-9 * 9 * nn * d.C * d.O * d.OH * d.OW);
    });
    launch(rt.kernel("conv_s2w_cpu", "conv3x3_s2_bwd_w_oc", opts), {size_t(d.C), size_t(OB), size_t(nn) * cpi},
           {1, 1, 1}, d.C, d.O, d.OH, d.OW, d.H, d.W, OP, rpc, cpi, n0, x, gyT->mem(), nchunks > 1 ? part->mem() : gw);
  }
  if (nchunks > 1) sum_partials(int(len), nchunks, part->mem(), gw);
  return true;
}

}  // namespace detail
}  // namespace semm
