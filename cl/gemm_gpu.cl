// GPU-shaped GEMM: TS x TS work-groups, local-memory tiles, each work-item computes WPT outputs
// along N. Layout and semantics: see host/gemm.h.
#ifndef TS
#define TS 16
#endif

inline float load_a(__global const float* A, int ta, int lda, int M, int K, int m, int k) {
  if (m >= M || k >= K) return 0.f;
  return ta ? A[(long)k * lda + m] : A[(long)m * lda + k];
}
inline float load_b(__global const float* B, int tb, int ldb, int K, int N, int k, int n) {
  if (k >= K || n >= N) return 0.f;
  return tb ? B[(long)n * ldb + k] : B[(long)k * ldb + n];
}

__kernel __attribute__((reqd_work_group_size(TS, TS, 1)))
void gemm_tiled(int ta, int tb, int M, int N, int K, float alpha, float beta,
                __global const float* A, long offA, int lda, long strideA,
                __global const float* B, long offB, int ldb, long strideB,
                __global float* C, long offC, int ldc, long strideC) {
  const int lx = get_local_id(0), ly = get_local_id(1);
  const int n = get_group_id(0) * TS + lx;
  const int m = get_group_id(1) * TS + ly;
  const int b = get_global_id(2);
  A += offA + b * strideA;
  B += offB + b * strideB;
  C += offC + b * strideC;
  __local float As[TS][TS + 1];
  __local float Bs[TS][TS + 1];
  float acc = 0.f;
  for (int k0 = 0; k0 < K; k0 += TS) {
    As[ly][lx] = load_a(A, ta, lda, M, K, get_group_id(1) * TS + ly, k0 + lx);
    Bs[ly][lx] = load_b(B, tb, ldb, K, N, k0 + ly, get_group_id(0) * TS + lx);
    barrier(CLK_LOCAL_MEM_FENCE);
    for (int kk = 0; kk < TS; ++kk) acc = fma(As[ly][kk], Bs[kk][lx], acc);
    barrier(CLK_LOCAL_MEM_FENCE);
  }
  if (m < M && n < N) {
    long idx = (long)m * ldc + n;
    C[idx] = beta == 0.f ? alpha * acc : alpha * acc + beta * C[idx];
  }
}
