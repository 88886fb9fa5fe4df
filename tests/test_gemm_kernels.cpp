// Correctness of the CPU-shaped GEMM (cl/gemm_cpu.cl) and the GPU-shaped one (cl/gemm_gpu.cl),
// both run on whatever OpenCL device the runtime picks (PoCL CPU in CI), against a
// double-precision host reference (tolerance: tests/kernel_check.h).
#include <doctest/doctest.h>

#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "host/gemm.h"
#include "host/runtime.h"
#include "kernel_check.h"

using namespace semm;
using namespace semm::test;

namespace {

struct Case {
  bool ta, tb;
  int M, N, K;
  float alpha, beta;
  int batch = 1;
  int pad = 0;                          // extra leading-dimension padding
  long off = 0;                         // offset of A, B and C
  bool bcastA = false, bcastB = false;  // batch stride 0
};

// Runs one case through gemm_fn and checks it; returns the number of bad elements.
template <class F>
int run_case(const Case& c, F gemm_fn, std::mt19937& g) {
  GemmDesc d;
  d.ta = c.ta;
  d.tb = c.tb;
  d.M = c.M;
  d.N = c.N;
  d.K = c.K;
  d.alpha = c.alpha;
  d.beta = c.beta;
  d.batch = c.batch;
  const int ar = c.ta ? c.K : c.M, ac = c.ta ? c.M : c.K;  // stored A is ar x ac
  const int br = c.tb ? c.N : c.K, bc = c.tb ? c.K : c.N;
  d.lda = ac + c.pad;
  d.ldb = bc + c.pad;
  d.ldc = c.N + c.pad;
  d.offA = c.off;
  d.offB = c.off + 1;
  d.offC = c.off + 2;
  const long sizeA = long(ar) * d.lda, sizeB = long(br) * d.ldb, sizeC = long(c.M) * d.ldc;
  d.strideA = c.bcastA ? 0 : sizeA + 5;
  d.strideB = c.bcastB ? 0 : sizeB + 3;
  d.strideC = sizeC + 7;
  const size_t nA = size_t(d.offA + d.strideA * (c.batch - 1) + sizeA + 1);
  const size_t nB = size_t(d.offB + d.strideB * (c.batch - 1) + sizeB + 1);
  const size_t nC = size_t(d.offC + d.strideC * (c.batch - 1) + sizeC + 1);
  std::vector<float> hA = randv(nA, g), hB = randv(nB, g), hC = randv(nC, g);
  if (c.beta == 0.f)  // beta == 0 must not read C: poison it
    for (auto& x : hC) x = std::numeric_limits<float>::quiet_NaN();
  // Elements outside the logical C blocks must be left alone: mark them with a sentinel.
  std::vector<char> inside(nC, 0);
  for (int b = 0; b < c.batch; ++b)
    for (int m = 0; m < c.M; ++m)
      for (int n = 0; n < c.N; ++n) inside[size_t(d.offC + b * d.strideC + long(m) * d.ldc + n)] = 1;
  for (size_t i = 0; i < nC; ++i)
    if (!inside[i]) hC[i] = 12345.f;
  BufferPtr dA = upload(hA), dB = upload(hB), dC = upload(hC);
  gemm_fn(d, dA->mem(), dB->mem(), dC->mem());
  std::vector<float> out = download(dC, nC);
  int bad = 0;
  for (size_t i = 0; i < nC; ++i)
    if (!inside[i] && out[i] != 12345.f) ++bad;
  for (int b = 0; b < c.batch; ++b)
    for (int m = 0; m < c.M; ++m)
      for (int n = 0; n < c.N; ++n) {
        double s = 0, sa = 0;
        for (int k = 0; k < c.K; ++k) {
          double a = hA[size_t(d.offA + b * d.strideA + (c.ta ? long(k) * d.lda + m : long(m) * d.lda + k))];
          double bb = hB[size_t(d.offB + b * d.strideB + (c.tb ? long(n) * d.ldb + k : long(k) * d.ldb + n))];
          s += a * bb;
          sa += std::fabs(a * bb);
        }
        size_t ci = size_t(d.offC + b * d.strideC + long(m) * d.ldc + n);
        double ref = c.alpha * s, scale = std::fabs(c.alpha) * sa;
        if (c.beta != 0.f) {
          ref += double(c.beta) * hC[ci];
          scale += std::fabs(double(c.beta) * hC[ci]);
        }
        double err = std::fabs(double(out[ci]) - ref);
        if (!(err <= tol(c.K, scale))) {
          if (bad < 3)
            std::printf("  mismatch b=%d m=%d n=%d: got %.9g want %.9g (tol %.3g)\n", b, m, n, out[ci], ref,
                        tol(c.K, scale));
          ++bad;
        }
      }
  return bad;
}

std::vector<Case> gemm_cases() {
  std::vector<Case> cs;
  const int sz[] = {1, 3, 17, 31, 65};
  int i = 0;
  for (int M : sz)
    for (int N : sz)
      for (int K : sz) {
        bool ta = (i & 1) != 0, tb = (i & 2) != 0;
        float alpha = (i % 3 == 0) ? 1.f : -0.75f;
        float beta = (i % 4 == 0) ? 0.f : (i % 4 == 1 ? 1.f : 0.5f);
        Case c{ta, tb, M, N, K, alpha, beta};
        c.pad = (i % 5 == 0) ? 3 : 0;
        c.off = (i % 7 == 0) ? 11 : 0;
        cs.push_back(c);
        ++i;
      }
  // all four transpose combinations on non-trivial shapes
  for (int t = 0; t < 4; ++t) {
    cs.push_back(Case{(t & 1) != 0, (t & 2) != 0, 65, 97, 31, 1.f, 0.f, 1, 1, 5});
    cs.push_back(Case{(t & 1) != 0, (t & 2) != 0, 12, 64, 40, 2.f, -1.f});  // exact blocks, in-place B
    cs.push_back(Case{(t & 1) != 0, (t & 2) != 0, 24, 96, 9, 1.f, 0.f});    // exact blocks, packed B
    // batched, with strides, offsets and broadcasts (stride 0)
    Case b{(t & 1) != 0, (t & 2) != 0, 17, 33, 19, 0.5f, 0.25f, 3, 2, 3};
    cs.push_back(b);
    b.bcastA = true;
    cs.push_back(b);
    b.bcastA = false;
    b.bcastB = true;
    cs.push_back(b);
    Case b2{(t & 1) != 0, (t & 2) != 0, 5, 70, 13, 1.f, 0.f, 4, 0, 0, false, true};  // in-place B, bcast B
    cs.push_back(b2);
    // fused packing path (>= 16 panel x batch items), batched, edge panel, broadcast B
    Case f{(t & 1) != 0, (t & 2) != 0, 29, 300, 37, 1.f, 0.5f, 2, 1, 4, false, t >= 2};
    cs.push_back(f);
  }
  cs.push_back(Case{false, false, 7, 9, 0, 1.f, 0.5f});        // K == 0: C = beta * C
  cs.push_back(Case{false, false, 7, 9, 0, 1.f, 0.f});         // K == 0, beta == 0: C = 0
  cs.push_back(Case{false, true, 13, 1100, 2100, 1.f, 0.5f});  // K chunks and N chunks of the packed path
  cs.push_back(Case{true, false, 3, 257, 2049, 1.f, 0.f});     // K chunks on the in-place-B path
  cs.push_back(Case{false, true, 600, 520, 1000, 1.f, 0.5f});  // K chunks x 2 row-block groups, fused
  for (int t = 0; t < 4; ++t)  // fused with several panels per work-item (>= 256 panel x batch items)
    cs.push_back(Case{(t & 1) != 0, (t & 2) != 0, 13, 8200, 5, 1.f, t == 1 ? 0.5f : 0.f, 1, 2, 1});
  for (int t = 0; t < 4; ++t) {  // ... where the last work-item's run of panels ends in a partial panel
    cs.push_back(Case{(t & 1) != 0, (t & 2) != 0, 13, 8264, 5, 1.f, t == 2 ? 0.5f : 0.f, 1, 2, 1});  // 12 x 32 tile
    cs.push_back(Case{(t & 1) != 0, (t & 2) != 0, 16, 12400, 5, 1.f, t == 1 ? 0.5f : 0.f, 1, 0, 3});  // 8 x 48 tile
  }
  cs.push_back(Case{false, false, 25, 4100, 7, 1.f, 0.f, 2, 0, 0, false, true});
  // few rows, N >= 4096: at 8 floats the 4 x 16 tile (M = 20, 32) and __local panels, over 3 K chunks
  for (int t = 0; t < 4; ++t)
    cs.push_back(Case{(t & 1) != 0, (t & 2) != 0, 20, 4100, 700, 1.f, t == 1 ? 0.5f : 0.f, 2, 1, 3, false, t == 3});
  cs.push_back(Case{false, false, 32, 4112, 288, 1.f, 0.f});
  for (int t = 0; t < 4; ++t) {  // long K, few tiles: split-K partial products (with a remainder range)
    cs.push_back(Case{(t & 1) != 0, (t & 2) != 0, 17, 31, 5003, -0.75f, t % 2 ? 0.5f : 0.f, 1, 2, 7});
    cs.push_back(Case{(t & 1) != 0, (t & 2) != 0, 64, 288, 4100, 1.f, 1.f});  // a weight-gradient shape
    cs.push_back(Case{(t & 1) != 0, (t & 2) != 0, 3, 2, 16411, 1.f, t == 3 ? -1.f : 0.f, 1, 1, 3});
  }
  for (int t = 0; t < 4; ++t) {  // tall and narrow: solved as C^T = op(B)^T op(A)^T (transposed store)
    cs.push_back(Case{(t & 1) != 0, (t & 2) != 0, 520, 70, 33, 1.f, t == 2 ? 0.5f : 0.f, 1, 1, 3});
    cs.push_back(Case{(t & 1) != 0, (t & 2) != 0, 260, 40, 17, -1.f, 0.25f, 2, 0, 2, t == 1, t == 3});
    cs.push_back(Case{(t & 1) != 0, (t & 2) != 0, 530, 300, 37, 1.f, t == 1 ? 0.5f : 0.f});  // N <= M < 4 N
  }
  return cs;
}

std::string name(const Case& c) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "ta=%d tb=%d M=%d N=%d K=%d alpha=%g beta=%g batch=%d pad=%d off=%ld bcast=%d%d", c.ta,
                c.tb, c.M, c.N, c.K, c.alpha, c.beta, c.batch, c.pad, c.off, c.bcastA, c.bcastB);
  return buf;
}

}  // namespace

TEST_CASE("gemm_cpu matches a double-precision reference") {
  std::mt19937 g(1234);
  for (int simd : {16, 8}) {
    SimdScope scope(simd);
    for (const Case& c : gemm_cases()) {
      INFO(name(c) << " simd " << simd);
      CHECK(run_case(c, gemm_cpu, g) == 0);
    }
  }
}

TEST_CASE("gemm_gpu matches a double-precision reference") {
  std::mt19937 g(4321);
  for (const Case& c : gemm_cases()) {
    if (long(c.M) * c.N * c.K > 5000000) continue;  // the tiled kernel is slow on a CPU device
    INFO(name(c));
    CHECK(run_case(c, gemm_gpu, g) == 0);
  }
}
