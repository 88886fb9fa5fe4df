// Winograd F(4x4, 3x3) for the stride-1 3x3 forward and input gradient (cl/conv_wino4_cpu.cl):
// the 16-phase split of the zero-bordered input, the 6x6 weight transform, and one launch of
// persistent work-items over (image, 16-tile vectors, out-channel group) jobs; the weight
// gradient (cl/conv_wino4_grad_cpu.cl: the channels-last copy of the input, one work-item per
// compute unit over ranges of tile jobs, the sum of their partials); and the job split shared
// with F(2x2) (wino_jobs). The choice of F(4x4) over F(2x2) or the direct kernels is made in
// host/conv_direct_cpu.cpp.
#include <algorithm>
#include <string>

#include "host/conv_raw.h"

namespace semm {
namespace detail {

namespace {
// The F(4x4) weight gradient's ranges of jobs with partial sums of their own (8 against one
// per compute unit on a 2-unit machine, in-run alternation over the bench list, 2 runs:
// 0.59-1.47x as fast, median 0.97; 16: 0.78-1.10), and the partial sums' bytes in all (8 ranges
// at 512 channels would take 302 MB; this cap keeps 4).
constexpr size_t kTileRanges = 8;
// ... and the default job size in tiles (16, 32, 64 and 128 ran alike, measured on a first version
// with the output gradient copied channels-last too; the caller gives one work-item per compute
// unit: 4 and 8 per unit ran 0.68-1.02x as fast).
constexpr int kJobTiles = 64;
constexpr size_t kMaxPartialBytes = size_t(160) << 20;
}  // namespace

WinoJobs wino_jobs(int N, int TH, int TW, int vt, int OBN, size_t max_items, bool dense) {
  WinoJobs j;
  // F(2x2): vectors of 16 tiles along tile rows unless the row tails waste more lanes than
  // flattening (over rows of TW + 1 phase columns); dense (F(4x4)): over the TH x TW tiles.
  j.nvr = int(ceil_div(size_t(TW), 16));
  const double row_use = double(TW) / (j.nvr * 16.0);
  const double flat_use = double(TH) * TW / double(round_up(size_t(TH) * (TW + 1), 16));
  j.rowmode = !dense && TW >= 16 && row_use >= flat_use;
  const size_t nvec = dense ? ceil_div(size_t(TH) * TW, 16)
                      : j.rowmode ? size_t(TH) * j.nvr
                                  : ceil_div(size_t(TH) * (TW + 1), 16);
  j.nblk = int(ceil_div(nvec, size_t(vt)));
  // Few jobs (small images): split the out-channel blocks too, while each keeps >= 4 of them.
  j.nobg = 1;
  while (size_t(N) * j.nblk * j.nobg < max_items && OBN / (2 * j.nobg) >= 4) j.nobg *= 2;
  j.jobs = size_t(N) * j.nblk * j.nobg;
  j.items = std::min(j.jobs, max_items);
  return j;
}

void conv3x3_winograd4(const Wino4Args& a) {
  auto& rt = Runtime::get();
  const int TH = a.H / 4, TW = a.W / 4;
  // 16 phase planes of (TH + 1) x TW, slack for the last vector's over-reads, the apart column
  const int PQ = int(round_up(size_t(TH + 1) * TW + 16 + TH + 1, 16));
  // "Same" inputs whose tile rows are whole 16-tile vectors (-DRAW=1), or 32 wide with two tile
  // rows per vector (-DRAW=2), are read in place, without the phase split (a pass over the input).
  // In-run alternation against the split, speed ratios: batch 4 fwd c32 256^2 1.29-1.31, c64 128^2
  // 1.27-1.34, c128 64^2 1.21-1.25, bwd data c32 256^2 1.20; batch 18 c32 256^2 1.21-1.39 (the
  // kernel itself as fast, the split's pass saved). 32^2: c128 batch 1 / 4 1.13-1.25 / 1.33, c256
  // 1.27 / 1.09-1.14, batch 18 1.43-1.49, bwd data c256 batch 1 1.22.
  const int raw = a.spad != 1 || a.SH != a.H || a.SW != a.W ? 0 : TW % 16 == 0 ? 1 : TW == 8 ? 2 : 0;
  const std::string opts = "-DRO=" + std::to_string(a.ro) + " -DVT=" + std::to_string(a.vt);
  BufferPtr xq;
  if (!raw) {
    xq = rt.alloc(size_t(a.N) * a.INC * 16 * PQ * sizeof(float));
    launch(rt.kernel("conv_wino4_cpu", "phase_split4", opts), {size_t(a.N) * a.INC, 4}, {1, 1}, a.SH, a.SW, a.spad,
           TH + 1, TW, PQ, a.src, xq->mem());
  }
  const int OBN = int(ceil_div(size_t(a.OUTC), a.ro));
  const WinoJobs j = wino_jobs(a.N, TH, TW, a.vt, OBN, a.items, true);
  const size_t TB = size_t(16) * a.vt, MB = ceil_div(size_t(OBN), size_t(j.nobg));
  // Out-channel blocks per chunk of M: V (36 x INC x TB) and M (36 x OBC x RO x TB) in 3/4 of L2
  const size_t vbytes = size_t(36) * a.INC * TB * sizeof(float), mblock = size_t(36) * a.ro * TB * sizeof(float);
  const size_t budget = rt.l2_bytes() * 3 / 4;
  const size_t OBC = std::min(MB, std::max<size_t>(1, budget > vbytes ? (budget - vbytes) / mblock : 1));
  BufferPtr up = rt.alloc(size_t(36) * OBN * a.INC * a.ro * sizeof(float));
  launch(rt.kernel("conv_wino4_cpu", "wino4_weights", opts), {ceil_div(size_t(a.INC), 8), size_t(OBN)}, {1, 1}, a.INC,
         a.OUTC, OBN, a.flip, a.w, up->mem());
  BufferPtr scratch = rt.alloc(j.items * 36 * (size_t(a.INC) + OBC * a.ro) * TB * sizeof(float));
  if (a.tag) a.tag();
  launch(rt.kernel("conv_wino4_cpu", "wino4_fwd", opts + (raw ? " -DRAW=" + std::to_string(raw) : "")), {j.items}, {1}, a.INC, a.OUTC, TH, TW,
         PQ, j.nblk, int(j.jobs), OBN, j.nobg, int(OBC), raw ? a.src : xq->mem(), up->mem(), scratch->mem(), a.out,
         int(rt.stream_stores(size_t(a.N) * a.OUTC * a.H * a.W * sizeof(float))));
}

void conv3x3_winograd4_weight_grad(const Wino4GradArgs& a) {
  auto& rt = Runtime::get();
  const int TH = a.H / 4, TW = a.W / 4, PH = a.H + 2, PW = a.W + 2;
  const int CP = int(round_up(size_t(a.C), 16));
  const std::string opts = "-DRO=" + std::to_string(a.ro);
  cl_kernel kcl = rt.kernel("conv_wino4_grad_cpu", "to_channels_last", opts);
  const size_t xt_bytes = size_t(a.N) * PH * PW * CP * sizeof(float);
  BufferPtr xT = rt.alloc(xt_bytes);
  launch(kcl, {size_t(PH), size_t(a.N), size_t(CP / 16)}, {1, 1, 1}, a.C, a.SH, a.SW, a.pad, PH, PW, CP, a.x,
         xT->mem(), int(rt.stream_stores(xt_bytes)));
  const long T = long(a.N) * TH * TW;
  const int tb = a.tb > 0 ? a.tb : kJobTiles;
  const int njobs = int(ceil_div(size_t(T), size_t(tb)));
  // Ranges of jobs, each with its own partial M (36 x O x C floats): their number follows the
  // sizes only (kTileRanges, at most kMaxPartialBytes of partials in all), so the sums are the
  // same bit for bit whatever the number of compute units (test_mpi compares runs with 1 and 2).
  // The ranges go to at most `items` work-items; where there are fewer ranges than items, groups
  // of out channels too (each transforms the job's input again), of at least 16 channels.
  const size_t range_bytes = size_t(36) * round_up(size_t(a.O), size_t(a.ro)) * CP * sizeof(float);
  const size_t max_ranges = std::max<size_t>(1, kMaxPartialBytes / range_bytes);
  const int NR = int(std::min({kTileRanges, size_t(njobs), max_ranges}));
  const int NI = int(std::min(a.items, size_t(NR)));
  int NG = 1;
  while (size_t(NI) * NG * 2 <= a.items && a.O >= 32 * NG) NG *= 2;
  const int OG = int(ceil_div(size_t(a.O), size_t(NG))), OGP = int(round_up(size_t(OG), size_t(a.ro)));
  const size_t items = size_t(NI) * NG;
  BufferPtr scratch = rt.alloc(items * 36 * size_t(tb) * (CP + OGP) * sizeof(float));
  BufferPtr mpart = rt.alloc(size_t(NG) * NR * 36 * size_t(OGP) * CP * sizeof(float));
  if (a.tag) a.tag();
  launch(rt.kernel("conv_wino4_grad_cpu", "wino4_grad", opts), {items}, {1}, a.O, CP, OG, OGP, NR, NI, TH, TW, T,
         tb, njobs, xT->mem(), a.gy, scratch->mem(), mpart->mem());
  launch(rt.kernel("conv_wino4_grad_cpu", "wino4_grad_out", opts), {size_t(CP / 16), size_t(a.O)}, {1, 1}, a.O, a.C,
         CP, OG, OGP, NR, mpart->mem(), a.gw);
}

}  // namespace detail
}  // namespace semm
