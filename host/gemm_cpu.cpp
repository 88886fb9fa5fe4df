// CPU-shaped GEMM driver (kernels: cl/gemm_cpu.cl). One build of cl/gemm_cpu.cl (-DRM -DVN),
// three kernels, all with work-group size 1. Nothing here waits: every launch is queued.
//
// Blocking (GotoBLAS-style, sized for a core's L2):
//   K is walked in chunks of kc (beta = 1 after the first chunk); kc is the whole K when all of
//   A (M x K) fits the L2 budget, otherwise as large as possible with M x kc in budget, but at
//   least kMinKC.
//   For each K chunk, A is packed once; B is packed in N chunks of at most kBpBudget bytes.
//   Row blocks are launched in groups whose packed A (group x kc) fits the L2 budget; inside a
//   launch work-items run row block fastest, so a thread keeps one B panel (kc x NB) in L1/L2
//   while it walks the L2-resident A group.
#include <algorithm>
#include <cstdlib>
#include <string>

#include "host/gemm.h"

namespace semm {

namespace {
constexpr int kRM = 12;                        // rows of C per work-item
constexpr int kVN = 2;                         // float16 vectors per row
constexpr int kNB = 16 * kVN;                  // columns of C per work-item
constexpr int kPK = 256;                       // k rows per packing work-item, one block (PK)
constexpr int kPR = 8;                         // k rows per packing work-item, all blocks (PR)
constexpr int kMaxKC = 4608;                   // a B panel (kMaxKC x NB floats) is 576 KiB
constexpr int kMinKC = 512;
constexpr size_t kL2Budget = size_t(1) << 20;  // bytes of packed A kept hot per core
static size_t kBpBudget = getenv("BPB") ? size_t(atof(getenv("BPB"))*1048576) : size_t(1) << 20;  // bytes of packed B per N chunk

const std::string& options() {
  static const std::string o = "-DRM=" + std::to_string(kRM) + " -DVN=" + std::to_string(kVN);
  return o;
}
size_t cdiv(size_t a, size_t b) { return (a + b - 1) / b; }
}  // namespace

void gemm_cpu(const GemmDesc& d, cl_mem A, cl_mem B, cl_mem C) {
  if (d.M <= 0 || d.N <= 0 || d.batch <= 0) return;
  auto& rt = Runtime::get();
  cl_kernel kpa = rt.kernel("gemm_cpu", "pack_a", options());
  cl_kernel kpb = rt.kernel("gemm_cpu", "pack_b", options());
  cl_kernel kmm = rt.kernel("gemm_cpu", "gemm_micro", options());

  const int M = d.M, N = d.N, K = d.K;
  const int mblocks = int(cdiv(size_t(M), kRM));
  const int batchA = d.strideA == 0 ? 1 : d.batch;
  const int batchB = d.strideB == 0 ? 1 : d.batch;
  // B in place: no reuse across row blocks, so packing would only add traffic.
  const bool direct_b = !d.tb && mblocks == 1 && N >= kNB;

  // K chunking: equal chunks of at most kc_max.
  const size_t a_row_bytes = size_t(mblocks) * kRM * sizeof(float);
  int kc_max = int(std::min<size_t>(kMaxKC, std::max<size_t>(kMinKC, kL2Budget / a_row_bytes)));
  const int nk = std::max(1, int(cdiv(size_t(K), size_t(kc_max))));
  const int kc_even = int(cdiv(size_t(K), size_t(nk)));
  // Row-block groups whose packed A fits the budget.
  const int group = std::max(1, int(std::min<size_t>(size_t(mblocks),
                                                     kL2Budget / (size_t(kRM) * std::max(kc_even, 1) * 4))));

  for (int k0 = 0; k0 == 0 || k0 < K; k0 += kc_even) {
    const int kc = std::min(kc_even, K - k0);
    const float beta = k0 == 0 ? d.beta : 1.f;
    const long offA = d.offA + long(k0) * (d.ta ? d.lda : 1);
    const long offB = d.offB + long(k0) * (d.tb ? 1 : d.ldb);

    // Pack A (all row blocks of this K chunk, once per distinct A).
    const long strideAp = d.strideA == 0 ? 0 : long(mblocks) * kRM * kc;
    BufferPtr ap = rt.alloc(std::max<size_t>(1, size_t(batchA) * mblocks * kRM * size_t(kc)) * sizeof(float));
    if (kc > 0)
      launch(kpa, {d.ta ? 1 : size_t(mblocks), cdiv(size_t(kc), d.ta ? kPR : kPK), size_t(batchA)}, {1, 1, 1},
             int(d.ta), M, kc, mblocks, A, offA, d.lda, d.strideA, ap->mem());

    if (direct_b) {
      launch(kmm, {size_t(mblocks), cdiv(size_t(N), kNB), size_t(d.batch)}, {1, 1, 1}, M, N, kc, d.alpha, beta,
             ap->mem(), strideAp, B, offB, long(1), d.ldb, d.strideB, 1, 0, C, d.offC, d.ldc, d.strideC, 0);
      if (K == 0) break;
      continue;
    }
    // Pack B in N chunks whose packed panels (all batches) stay within kBpBudget.
    const size_t nblocks_all = cdiv(size_t(N), kNB);
    const size_t panel_bytes = size_t(std::max(kc, 1)) * kNB * sizeof(float) * size_t(batchB);
    const size_t chunk_blocks = std::max<size_t>(1, std::min(nblocks_all, kBpBudget / panel_bytes));
    for (size_t nb0 = 0; nb0 < nblocks_all; nb0 += chunk_blocks) {
      const size_t nbc = std::min(chunk_blocks, nblocks_all - nb0);
      const int nbase = int(nb0 * kNB);
      const long panelB = long(kc) * kNB;
      const long strideBp = d.strideB == 0 ? 0 : long(nbc) * panelB;
      BufferPtr bp = rt.alloc(std::max<size_t>(1, size_t(batchB) * nbc * size_t(panelB)) * sizeof(float));
      if (kc > 0)
        launch(kpb, {d.tb ? nbc : 1, cdiv(size_t(kc), d.tb ? kPK : kPR), size_t(batchB)}, {1, 1, 1}, int(d.tb), N,
               kc, nbase, int(nbc), B, offB, d.ldb, d.strideB, bp->mem());
      for (int mb0 = 0; mb0 < mblocks; mb0 += group)
        launch(kmm, {size_t(std::min(group, mblocks - mb0)), nbc, size_t(d.batch)}, {1, 1, 1}, M, N, kc, d.alpha,
               beta, ap->mem(), strideAp, bp->mem(), long(0), panelB, kNB, strideBp, 0, nbase, C, d.offC, d.ldc,
               d.strideC, mb0);
    }
    if (K == 0) break;
  }
}

}  // namespace semm
