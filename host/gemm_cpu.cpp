// CPU-shaped GEMM driver (kernels: cl/gemm_cpu.cl). Builds of cl/gemm_cpu.cl (-DRM -DVN: tiles
// 12 x 32 and 8 x 48 on 16-float devices, 6 x 16 on 8-float ones), three kernels each, all with
// work-group size 1. Nothing here waits:
// every launch is queued.
//
// Blocking (GotoBLAS-style, sized for a core's L2; the budgets below are for a 2 MiB L2 and
// scale with Runtime::l2_bytes):
//   K is walked in chunks of kc (beta = 1 after the first chunk); kc is the whole K when all of
//   A (M x K) fits the L2 budget, otherwise as large as possible with M x kc in budget, but at
//   least kMinKC.
//   For each K chunk, A is packed once. Row blocks are launched in groups whose packed A
//   (group x kc) fits the L2 budget.
//   Fused path (enough panels): one work-item per B panel packs that panel (kc x NB) into a
//   scratch slot and runs every row block of the group against it, so the panel is read once
//   from memory and then stays in its core's L1/L2 while the core walks the L2-resident A group.
//   Otherwise B is packed by pack_b in N chunks and one work-item runs per (row block, panel),
//   row block fastest (same reuse, more parallelism for narrow N).
//   With many panels a fused work-item takes kFusedPanels adjacent panels, so B rows are read
//   as long contiguous runs. A tall, narrow problem (few panels, M >= 4 N) is solved as
//   C^T = op(B)^T op(A)^T with a transposed store. A single row block with B not transposed
//   reads B in place (no reuse to win).
//   Fused on 8-float devices (16-float ones: up to 512 rows): the work-item packs its panels into
//   __local memory (-DLPANEL build) instead of a global scratch slot, and runs every row block
//   against them (one group; A then streams from L3 when it exceeds the L2 budget). PoCL's CPU
//   driver gives each thread one local area, reused by every work-group it runs, so the packed
//   copy stays in that core's cache and is never written back to memory; and there is no scratch,
//   so one launch covers all panels of a K chunk.
//   Kernel arguments are sticky on the shared cl_kernel: every launch sets all of them.
#include <algorithm>
#include <cstdlib>
#include <string>

#include "host/gemm.h"

namespace semm {

namespace {
// Two micro-kernel tiles (rows x columns of C per work-item), each its own build of
// cl/gemm_cpu.cl. 12 x 32 is the faster one when neither pads (1024^3: ~10 % over 8 x 48); 8 x 48
// wins where M is a multiple of 8 but not of 12 (M = 32, 64: 12 x 32 computes 12.5 % padding).
struct Tile {
  int rm, vn, nb;
};
constexpr Tile kTile12{12, 2, 32};
constexpr Tile kTile8{8, 3, 48};
// 8-float devices (16 ymm registers, Runtime::simd): 6 x 16, 12 accumulators plus 2 B vectors and
// a broadcast, BLIS's Haswell shape. 12 x 32 spills there (48 registers): 1024^3 53 -> 116
// GFLOP/s, m128 n16384 k1152 48 -> 83 (2-core Zen 3, AVX2).
constexpr Tile kTile6{6, 1, 16};
// 4 x 16 (8 accumulators) where 6 rows pad much more (M = 32: 36 rows computed). Per useful FLOP
// it runs at about kTile4Speed of 6 x 16 (in-run alternation, 2-core Zen 3: m64 n65536 k576,
// 3 % less padding, 1.00-1.08; m32 n65536 k288, 11 % less, 1.05).
constexpr Tile kTile4{4, 1, 16};
constexpr double kTile4Speed = 0.95;
// Its K loop is unrolled 4 times (-DKU=4). In-run alternation against no unrolling, 2 runs of
// the bench_kernels GEMM table (speed ratios, 2-core Zen 3): 256^3 1.07-1.21, 512^3 1.05-1.14,
// 1024^3 1.15-1.19, 2048^3 0.99-1.11, the convolution shapes 0.98-1.24; 2 and 8 measured the same
// as 4. The 16-float tiles too (2-core AVX-512 Xeon, 2 alternations): 1024^3 0.98-1.03, 2048^3
// 1.00-1.02, m128 n16384 k1152 1.00-1.04, m512 n256 k4608 1.01-1.18, m64 n65536 k576 1.03-1.53,
// m256 n4096 k2304 1.04-1.06.
constexpr double kTile8Speed = 0.9;  // 8 x 48 relative to 12 x 32 on unpadded work (bench_kernels)
constexpr int kPK = 256;       // k rows per packing work-item, one block (PK)
constexpr int kPR = 8;         // k rows per packing work-item, all blocks (PR)
constexpr int kMaxKC = 4608;   // a 32-column B panel (kMaxKC x 32 floats) is 576 KiB (of a 2 MiB L2)
constexpr int kMinKC = 512;
// 6 x 16 tile with M <= kSmallMMax and N >= kSmallMMinN: K chunks of at most kSmallMKC. Best of 5,
// 3 alternations, GFLOP/s (2-core Zen 3), against the L2-sized chunks: m128 n4096 k1152 98-140
// vs 73-98, m256 n4096 k2304 121-155 vs 115-118, m128 n16384 k1152 102-138 vs 110-117, m64
// n16384 k576 69-101 vs 70-96; slower with few panels (m512 n64 k4608 52-68 vs 75-93, m256 n1024
// k2304 75-110 vs 103-155) or many rows (2048^3 109-126 vs 123-167).
constexpr int kSmallMKC = 256, kSmallMMax = 256, kSmallMMinN = 4096;
// The same on 16-float devices with chunks of kSmallMKC16 up to kSmallMMax16 rows (2-core AVX-512
// Xeon, in-run alternation against L2-sized chunks, speed ratios, chunks of 128 / 288): m64 n16384
// k576 1.36 / 1.29, m64 n65536 k576 1.30 / 1.35, m128 n16384 k1152 1.06 / 1.12, m128 n65536 k1152
// 1.04 / 1.13, m256 n4096 k2304 0.92 / 0.99; 192 and 384 against 288 0.98-1.04 and 0.98-1.00;
// from 256 columns (m512 n64 k4608 as C^T, m128 n1024 k1152) 0.76-0.93, so not there. From 8192
// columns (kSmallMMinN16): whole K against the chunks m128 n4096 k1152 1.05-1.09, m64 n4608 k512
// (a stride-2 input gradient as C^T) 1.04-1.05, m64 n4096 k576 1.01; m64 n8192 k576 1.02 but
// m128 n8192 k1152 0.90, m64 n16384 k576 0.80.
constexpr int kSmallMKC16 = 288, kSmallMMax16 = 128, kSmallMMinN16 = 8192;
constexpr size_t kL2Ref = size_t(2) << 20;          // the L2 the constants here were tuned on
constexpr size_t kL2Budget = size_t(1) << 20;       // bytes of packed A kept hot per core (of kL2Ref)
constexpr size_t kFusedMinPanels = 16;              // fused packing needs this many (panel, batch) items
constexpr int kFusedPanels = 4;                     // panels per fused work-item when there are many
constexpr size_t kFusedBpBudget = size_t(8) << 20;  // bytes of B panels per fused launch
// LPANEL: in-run alternation against global scratch, 4 runs, speed ratios (2-core Zen 3):
// m32 n65536 k288 1.05-1.10, m64 n16384 k576 1.04-1.12, m64 n65536 k576 1.04-1.10, m128 n4096
// k1152 1.04-1.08, m128 n65536 k1152 0.98-1.16, m512 n64 k4608 1.01-1.05, 256^3 1.04-1.12.
// Repacking the panel for every row-block group was slower (m512 n256 k4608 0.90-0.93, 2048^3
// 0.88-0.93), so LPANEL runs one group, A streaming from L3, against the L2-sized groups of global
// panels (5 runs): 1024^3 1.01-1.07, 2048^3 1.03-1.15, m512 n256 k4608 1.06-1.14, m512 n4096
// k4608 0.98-1.11; an A chunk of 8.4 MB (m4096 n2048 k1024) 1.08, 16.8 MB 1.01, 33.6 MB (past
// the 32 MiB L3) 0.85, hence kLocalPanelAMax. On 16-float devices (2-core AVX-512 Xeon, 2 MiB L2)
// only up to kLocalPanelMaxM16 rows: m32 n65536 k288 1.28, m128 n4096 k1152 1.11, m256 n4096 k2304
// 1.06-1.09, m512 n4096 k4608 1.07, m512 n256 k4608 (solved as C^T, 256 rows) 1.05-1.08, m64 n65536
// k576 0.99-1.00, 512^3 1.04; but 1024^3 0.94-1.00, 2048^3 0.91-0.99.
constexpr int kLocalPanelMaxM16 = 512;
constexpr size_t kLocalPanelMax = size_t(256) << 10;  // bytes of __local panels, at most (and half the device's)
constexpr size_t kLocalPanelAMax = size_t(8) << 20;   // bytes of a packed A chunk, at most (and half the L3)
constexpr size_t kBpBudget = size_t(1) << 20;       // bytes of packed B per N chunk (separate packing)
constexpr int kSplitMinK = 1024;                    // split K only into ranges at least this long
constexpr size_t kSplitMaxTiles = 64;               // ... and only when C has fewer tiles than this
constexpr size_t kSplitItems = 128;                 // aim for tiles * S work-items
constexpr int kSplitMax = 16;

// the build options of a tile, made once (every GEMM call looks its kernels up by them)
const std::string& options(const Tile& t) {
  static const std::string o12 = "-DRM=12 -DVN=2 -DKU=4", o8 = "-DRM=8 -DVN=3 -DKU=4", o6 = "-DRM=6 -DVN=1 -DKU=4",
                           o4 = "-DRM=4 -DVN=1 -DKU=4";
  return t.rm == kTile4.rm ? o4 : t.rm == kTile6.rm ? o6 : t.rm == kTile8.rm ? o8 : o12;
}
static_assert(kTile12.rm == 12 && kTile12.vn == 2 && kTile8.rm == 8 && kTile8.vn == 3 && kTile6.rm == 6 &&
                  kTile6.vn == 1 && kTile4.rm == 4 && kTile4.vn == 1,
              "options() spells the tiles");

// The tile with the least padded work per unit of speed: 12 x 32 or 8 x 48 on 16-float devices,
// 6 x 16 or 4 x 16 on 8-float ones. SEMM_GEMM_TILE=12, 8, 6 or 4 forces one (A/B runs).
const Tile& pick_tile(int M, int N) {
  static const int forced = [] {
    const char* e = std::getenv("SEMM_GEMM_TILE");
    return e ? std::atoi(e) : 0;
  }();
  if (forced == 12 || forced == 8) return forced == 8 ? kTile8 : kTile12;
  if (forced == 6 || forced == 4) return forced == 4 ? kTile4 : kTile6;
  auto padded = [&](const Tile& t) { return double(ceil_div(size_t(M), t.rm) * t.rm) * double(ceil_div(size_t(N), t.nb) * t.nb); };
  if (Runtime::get().simd() == 8) return padded(kTile4) < kTile4Speed * padded(kTile6) ? kTile4 : kTile6;
  return padded(kTile8) < kTile8Speed * padded(kTile12) ? kTile8 : kTile12;
}
}  // namespace

namespace {
// ctr: the problem is the transpose of the caller's (C stored transposed).
void gemm_cpu_impl(const GemmDesc& d, cl_mem A, cl_mem B, cl_mem C, int ctr) {
  auto& rt = Runtime::get();
  const int M = d.M, N = d.N, K = d.K;
  const Tile& tile = pick_tile(M, N);
  const int rm = tile.rm, nb = tile.nb;
  const std::string& opts = options(tile);
  cl_kernel kpa = rt.kernel("gemm_cpu", "pack_a", opts);
  cl_kernel kpb = rt.kernel("gemm_cpu", "pack_b", opts);
  cl_kernel kmm = rt.kernel("gemm_cpu", "gemm_micro", opts);
  auto tag = [&] {
    return "M" + std::to_string(M) + " N" + std::to_string(N) + " K" + std::to_string(K) + " b" +
           std::to_string(d.batch) + (d.ta ? " ta" : "") + (d.tb ? " tb" : "");
  };
  const int mblocks = int(ceil_div(size_t(M), rm));
  const size_t nblocks_all = ceil_div(size_t(N), nb);
  const int batchA = d.strideA == 0 ? 1 : d.batch;
  const int batchB = d.strideB == 0 ? 1 : d.batch;
  // B in place: a single row block has no reuse, so packing would only add traffic.
  const bool direct_b = !d.tb && mblocks == 1 && N >= nb;
  // Fused: each work-item packs its own B panel and runs all row blocks of a group against it
  // (the panel stays in its core's cache); needs enough panels to keep the cores busy.
  const bool fused = !direct_b && nblocks_all * size_t(d.batch) >= kFusedMinPanels;
  // Narrow N, tall M (e.g. 512 x 64 x 4608, 512 x 256 x 4608): solve C^T = op(B)^T op(A)^T
  // instead, so the big operand streams through the fused panels once instead of being packed
  // and re-read (m512 n256 k4608: 166 -> 194-209 GFLOP/s, 3 alternations).
  if (!ctr && !fused && !direct_b && ceil_div(size_t(M), nb) * size_t(d.batch) >= kFusedMinPanels && N <= M) {
    GemmDesc t = d;
    t.ta = !d.tb, t.tb = !d.ta, t.M = d.N, t.N = d.M, t.lda = d.ldb, t.ldb = d.lda;
    t.offA = d.offB, t.offB = d.offA, t.strideA = d.strideB, t.strideB = d.strideA;
    gemm_cpu_impl(t, B, A, C, 1);
    return;
  }
  // Fused with many panels: a work-item packs kFusedPanels adjacent panels, so each row of B is
  // read as kFusedPanels*NB contiguous floats.
  const int pcount = fused && nblocks_all * size_t(d.batch) >= 4 * kFusedMinPanels * kFusedPanels ? kFusedPanels : 1;

  // K chunking: equal chunks of at most kc_max.
  // The A budget and the longest panel scale with this core's L2.
  const double l2s = double(rt.l2_bytes()) / double(kL2Ref);
  const size_t a_budget = size_t(double(kL2Budget) * l2s);
  const size_t a_row_bytes = size_t(mblocks) * rm * sizeof(float);
  int kc_cap = std::max(kMinKC, int(double(kMaxKC) * 32 / nb * l2s));
  // 6 x 16 tile, few rows, many panels (the convolution shapes): panels of at most kSmallMKC k's,
  // half of a 32 KiB L1, so a panel stays in L1 across its row blocks.
  const bool narrow = nb == kTile6.nb;  // the 8-float tile
  const bool small_m = M <= (narrow ? kSmallMMax : kSmallMMax16) && N >= (narrow ? kSmallMMinN : kSmallMMinN16);
  const int small_kc = narrow ? kSmallMKC : kSmallMKC16;
  if (small_m) kc_cap = small_kc;
  const size_t kc_min = small_m ? small_kc : kMinKC;
  const int kc_max = int(std::min<size_t>(size_t(kc_cap), std::max<size_t>(kc_min, a_budget / a_row_bytes)));
  const int nk = d.whole_k ? 1 : std::max(1, int(ceil_div(size_t(K), size_t(kc_max))));
  const int kc_even = int(ceil_div(size_t(K), size_t(nk)));
  // LPANEL (see the top): all row blocks in one group, the A chunk well within L3.
  const size_t a_chunk_bytes = size_t(mblocks) * rm * std::max(kc_even, 1) * sizeof(float);
  const size_t lp_bytes = size_t(pcount) * kc_even * nb * sizeof(float);
  const size_t lp_a_max = rt.l3_bytes() ? std::min(kLocalPanelAMax, rt.l3_bytes() / 2) : kLocalPanelAMax;
  const bool lpanel = fused && (rt.simd() == 8 || M <= kLocalPanelMaxM16) && K > 0 && a_chunk_bytes <= lp_a_max &&
                      lp_bytes <= std::min(kLocalPanelMax, rt.info().local_mem / 2);
  // Otherwise row-block groups whose packed A fits the budget, of even size.
  const int group_max =
      std::max(1, int(std::min<size_t>(size_t(mblocks), a_budget / (size_t(rm) * std::max(kc_even, 1) * 4))));
  const int ngroups = int(ceil_div(size_t(mblocks), size_t(group_max)));
  const int group = int(ceil_div(size_t(mblocks), size_t(ngroups)));
  cl_kernel kmm_l = lpanel ? rt.kernel("gemm_cpu", "gemm_micro", opts + " -DLPANEL") : nullptr;

  for (int k0 = 0; k0 == 0 || k0 < K; k0 += kc_even) {
    const int kc = std::min(kc_even, K - k0);
    const float beta = k0 == 0 ? d.beta : 1.f;
    const long offA = d.offA + long(k0) * (d.ta ? d.lda : 1);
    const long offB = d.offB + long(k0) * (d.tb ? 1 : d.ldb);

    // Pack A (all row blocks of this K chunk, once per distinct A).
    const long strideAp = d.strideA == 0 ? 0 : long(mblocks) * rm * kc;
    BufferPtr ap = rt.alloc(std::max<size_t>(1, size_t(batchA) * mblocks * rm * size_t(kc)) * sizeof(float));
    if (kc > 0)
      launch(kpa, {d.ta ? 1 : size_t(mblocks), ceil_div(size_t(kc), d.ta ? kPR : kPK), size_t(batchA)}, {1, 1, 1},
             int(d.ta), M, kc, mblocks, A, offA, d.lda, d.strideA, ap->mem());

    if (direct_b) {
      rt.set_profile_tag(tag);
      launch(kmm, {1, nblocks_all, size_t(d.batch)}, {1, 1, 1}, M, N, kc, d.alpha, beta, ap->mem(), strideAp, B, offB,
             long(1), d.ldb, d.strideB, 1, 0, C, d.offC, d.ldc, d.strideC, 0, 1, 0, int(d.tb), B, offB, d.ldb,
             d.strideB, 1, int(nblocks_all), ctr);
    } else if (lpanel) {  // one launch, one group: every work-item packs its own panels
      const long panelB = long(kc) * nb;
      rt.set_profile_tag(tag);
      launch(kmm_l, {1, ceil_div(nblocks_all, size_t(pcount)), size_t(d.batch)}, {1, 1, 1}, M, N, kc, d.alpha, beta,
             ap->mem(), strideAp, detail::LocalBytes{size_t(pcount) * panelB * sizeof(float)}, long(0), panelB, nb,
             long(0), 0, 0, C, d.offC, d.ldc, d.strideC, 0, mblocks, 1, int(d.tb), B, offB, d.ldb, d.strideB, pcount,
             int(nblocks_all), ctr);
    } else {
      // B panels in N chunks: a packed chunk (all batches) within the budget.
      const long panelB = long(kc) * nb;
      const size_t bbatch = fused ? size_t(d.batch) : size_t(batchB);  // fused: one slot per batch
      const size_t panel_bytes = size_t(std::max(kc, 1)) * nb * sizeof(float) * bbatch;
      const size_t budget = fused ? kFusedBpBudget : kBpBudget;
      const size_t chunk_min = fused ? std::min(nblocks_all, ceil_div(kFusedMinPanels, size_t(d.batch))) : 1;
      const size_t chunk_blocks = std::max(chunk_min, std::min(nblocks_all, budget / panel_bytes));
      for (size_t nb0 = 0; nb0 < nblocks_all; nb0 += chunk_blocks) {
        const size_t nbc = std::min(chunk_blocks, nblocks_all - nb0);
        const int nbase = int(nb0 * nb);
        const long strideBp = (!fused && d.strideB == 0) ? 0 : long(nbc) * panelB;
        BufferPtr bp = rt.alloc(std::max<size_t>(1, bbatch * nbc * size_t(panelB)) * sizeof(float));
        if (!fused && kc > 0)
          launch(kpb, {d.tb ? nbc : 1, ceil_div(size_t(kc), d.tb ? kPK : kPR), size_t(batchB)}, {1, 1, 1}, int(d.tb), N, kc,
                 nbase, int(nbc), B, offB, d.ldb, d.strideB, bp->mem());
        for (int mb0 = 0; mb0 < mblocks; mb0 += group) {
          const int gsize = std::min(group, mblocks - mb0);
          // fused: one work-item per panel runs the whole group; else one per (row block, panel)
          rt.set_profile_tag(tag);
          launch(kmm, {fused ? 1 : size_t(gsize), ceil_div(nbc, size_t(pcount)), size_t(d.batch)}, {1, 1, 1}, M, N, kc,
                 d.alpha, beta, ap->mem(), strideAp, bp->mem(), long(0), panelB, nb, strideBp, 0, nbase, C, d.offC,
                 d.ldc, d.strideC, mb0, fused ? gsize : 1, int(fused && mb0 == 0 && kc > 0), int(d.tb), B, offB, d.ldb,
                 d.strideB, pcount, int(nbc), ctr);
        }
      }
    }
    if (K == 0) break;
  }
}

// Long K, few tiles of C (e.g. convolution weight gradients, K = pixels): too little parallel work
// and too many sequential K chunks. K is cut into S equal ranges run as one batched GEMM into
// partial products (the remainder is added to the first), then summed in a fixed order.
bool gemm_cpu_split_k(const GemmDesc& d, cl_mem A, cl_mem B, cl_mem C) {
  const Tile& t = Runtime::get().simd() == 8 ? kTile6 : kTile12;
  const size_t tiles = ceil_div(size_t(d.M), t.rm) * ceil_div(size_t(d.N), t.nb);
  if (d.batch != 1 || d.K < 2 * kSplitMinK || tiles >= kSplitMaxTiles) return false;
  const int S = int(std::min<size_t>({size_t(kSplitMax), size_t(d.K / kSplitMinK), ceil_div(kSplitItems, tiles)}));
  if (S < 2) return false;
  auto& rt = Runtime::get();
  const int ks = d.K / S, rem = d.K - S * ks;
  const long MN = long(d.M) * d.N;
  BufferPtr part = rt.alloc(size_t(S) * MN * sizeof(float));
  GemmDesc p = d;
  p.K = ks, p.beta = 0.f, p.ldc = d.N, p.offC = 0, p.batch = S, p.strideC = MN;
  p.strideA = d.ta ? long(ks) * d.lda : ks;
  p.strideB = d.tb ? ks : long(ks) * d.ldb;
  gemm_cpu_impl(p, A, B, part->mem(), 0);
  if (rem > 0) {
    GemmDesc r = p;
    r.K = rem, r.beta = 1.f, r.batch = 1, r.strideA = r.strideB = r.strideC = 0;
    r.offA = d.offA + long(S) * (d.ta ? long(ks) * d.lda : ks);
    r.offB = d.offB + long(S) * (d.tb ? ks : long(ks) * d.ldb);
    gemm_cpu_impl(r, A, B, part->mem(), 0);
  }
  launch(rt.kernel("gemm_cpu", "sum_partials", options(t)), {size_t(d.M), ceil_div(size_t(d.N), 16)}, {1, 1}, d.M, d.N, S,
         part->mem(), d.beta, C, d.offC, d.ldc);
  return true;
}

}  // namespace

void gemm_cpu(const GemmDesc& d, cl_mem A, cl_mem B, cl_mem C) {
  if (d.M <= 0 || d.N <= 0 || d.batch <= 0) return;
  if (!d.whole_k && gemm_cpu_split_k(d, A, B, C)) return;
  gemm_cpu_impl(d, A, B, C, 0);
}

}  // namespace semm
