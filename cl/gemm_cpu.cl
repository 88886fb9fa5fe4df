// CPU-shaped GEMM (baseline): work-group size 1, each work-item computes an RM x 16 block of C
// in float16 accumulators; no local memory, no barriers. Semantics: host/gemm.h.
#ifndef RM
#define RM 4
#endif

inline float ld_a(__global const float* A, int ta, int lda, int m, int k) {
  return ta ? A[(long)k * lda + m] : A[(long)m * lda + k];
}
inline float ld_b(__global const float* B, int tb, int ldb, int k, int n) {
  return tb ? B[(long)n * ldb + k] : B[(long)k * ldb + n];
}

__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void gemm_block(int ta, int tb, int M, int N, int K, float alpha, float beta,
                __global const float* A, long offA, int lda, long strideA,
                __global const float* B, long offB, int ldb, long strideB,
                __global float* C, long offC, int ldc, long strideC) {
  const int n0 = get_global_id(0) * 16;
  const int m0 = get_global_id(1) * RM;
  const int b = get_global_id(2);
  A += offA + b * strideA;
  B += offB + b * strideB;
  C += offC + b * strideC;
  if (m0 + RM <= M && n0 + 16 <= N && !tb) {
    float16 acc[RM];
    for (int r = 0; r < RM; ++r) acc[r] = (float16)(0.f);
    for (int k = 0; k < K; ++k) {
      float16 bv = vload16(0, B + (long)k * ldb + n0);
      for (int r = 0; r < RM; ++r) acc[r] = fma((float16)(ld_a(A, ta, lda, m0 + r, k)), bv, acc[r]);
    }
    for (int r = 0; r < RM; ++r) {
      __global float* c = C + (long)(m0 + r) * ldc + n0;
      float16 out = alpha * acc[r];
      if (beta != 0.f) out += beta * vload16(0, c);
      vstore16(out, 0, c);
    }
    return;
  }
  for (int r = 0; r < RM && m0 + r < M; ++r)
    for (int j = 0; j < 16 && n0 + j < N; ++j) {
      float acc = 0.f;
      for (int k = 0; k < K; ++k) acc = fma(ld_a(A, ta, lda, m0 + r, k), ld_b(B, tb, ldb, k, n0 + j), acc);
      long idx = (long)(m0 + r) * ldc + n0 + j;
      C[idx] = beta == 0.f ? alpha * acc : alpha * acc + beta * C[idx];
    }
}
