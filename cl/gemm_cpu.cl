// CPU-shaped GEMM (semantics: host/gemm.h), built for PoCL's CPU devices.
//
// Shape of an OpenBLAS micro-kernel: work-group size 1, no local memory, no barriers. Each
// work-item computes an RM x NB block of C (NB = 16*VN) in RM*VN float16 accumulators that live
// in vector registers over the whole K loop. Per k it loads VN float16 rows of the B panel and
// RM scalars of the A panel (broadcast), RM*VN FMAs.
//
//   A panel (always packed by pack_a): [mblk][k][RM], zero-padded rows past M.
//   B panel: either packed by pack_b ([nblk][k][NB], zero-padded columns past N) or read in
//            place (row stride ldb) when B is not transposed and there is no reuse to win
//            (a single row block); then the last, partial panel is shifted left to stay in
//            bounds and only its new columns are stored.
// The host walks K in chunks of at most KC (beta = 1 after the first) and N in chunks whose
// packed panels fit in cache; work-items are ordered m-block fastest so consecutive
// work-items on a thread reuse the same B panel from L2.
#ifndef RM
#define RM 12
#endif
#ifndef VN
#define VN 2
#endif
#define NB (16 * VN)
#define PK 256  // k rows per packing work-item

// Ap[b][mb][k][r] = op(A)[mb*RM + r, k0 + k] (0 past M)
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void pack_a(int ta, int M, int K, __global const float* A, long offA, int lda, long strideA,
            __global float* Ap) {
  const int mb = get_global_id(0), kb = get_global_id(1), b = get_global_id(2);
  const int mblocks = get_global_size(0);
  A += offA + (long)b * strideA;
  __global float* out = Ap + ((long)b * mblocks + mb) * (long)K * RM;
  const int m0 = mb * RM;
  const int k1 = min(K, (kb + 1) * PK);
  if (m0 + RM <= M) {
    if (ta) {
      for (int k = kb * PK; k < k1; ++k) {
        __global const float* a = A + (long)k * lda + m0;
#pragma unroll
        for (int r = 0; r < RM; ++r) out[(long)k * RM + r] = a[r];
      }
    } else {
      for (int k = kb * PK; k < k1; ++k) {
#pragma unroll
        for (int r = 0; r < RM; ++r) out[(long)k * RM + r] = A[(long)(m0 + r) * lda + k];
      }
    }
  } else {
    for (int k = kb * PK; k < k1; ++k)
      for (int r = 0; r < RM; ++r) {
        const int m = m0 + r;
        out[(long)k * RM + r] = m < M ? (ta ? A[(long)k * lda + m] : A[(long)m * lda + k]) : 0.f;
      }
  }
}

// Bp[b][nb][k][j] = op(B)[k, n0 + nb*NB + j] (0 past N)
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void pack_b(int tb, int N, int K, int n0, __global const float* B, long offB, int ldb, long strideB,
            __global float* Bp) {
  const int nb = get_global_id(0), kb = get_global_id(1), b = get_global_id(2);
  const int nblocks = get_global_size(0);
  B += offB + (long)b * strideB;
  __global float* out = Bp + ((long)b * nblocks + nb) * (long)K * NB;
  const int c0 = n0 + nb * NB;
  const int k1 = min(K, (kb + 1) * PK);
  if (c0 + NB <= N && !tb) {
    for (int k = kb * PK; k < k1; ++k) {
      __global const float* src = B + (long)k * ldb + c0;
#pragma unroll
      for (int v = 0; v < VN; ++v) vstore16(vload16(v, src), v, out + (long)k * NB);
    }
  } else if (c0 + NB <= N) {
    for (int k = kb * PK; k < k1; ++k) {
      float t[NB];
#pragma unroll
      for (int j = 0; j < NB; ++j) t[j] = B[(long)(c0 + j) * ldb + k];
#pragma unroll
      for (int v = 0; v < VN; ++v) vstore16(vload16(v, t), v, out + (long)k * NB);
    }
  } else {
    for (int k = kb * PK; k < k1; ++k)
      for (int j = 0; j < NB; ++j) {
        const int n = c0 + j;
        out[(long)k * NB + j] = n < N ? (tb ? B[(long)n * ldb + k] : B[(long)k * ldb + n]) : 0.f;
      }
  }
}

// C[b][m, n] = alpha * sum_k Ap * Bpanel + beta * C (beta == 0: C is not read).
// Panel nb covers the columns n0 = nbase + nb*NB ...; with shift != 0 (in-place B, N >= NB) the
// panel actually starts at ns = min(n0, N - NB) and is read at Bp + offBp + ns + k*ldbp; with
// shift == 0 it is read at Bp + offBp + nb*panelB + k*ldbp.
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void gemm_micro(int M, int N, int K, float alpha, float beta,
                __global const float* Ap, long strideAp,
                __global const float* Bp, long offBp, long panelB, int ldbp, long strideBp, int shift, int nbase,
                __global float* C, long offC, int ldc, long strideC, int mb0) {
  const int mb = mb0 + get_global_id(0), nb = get_global_id(1), b = get_global_id(2);
  const int m0 = mb * RM;
  const int n0 = nbase + nb * NB;
  const int ns = shift ? min(n0, N - NB) : n0;
  __global const float* a = Ap + (long)b * strideAp + (long)mb * K * RM;
  __global const float* bp = Bp + offBp + (long)b * strideBp + (shift ? (long)ns : (long)nb * panelB);

  float16 acc[RM][VN];
#pragma unroll
  for (int r = 0; r < RM; ++r)
#pragma unroll
    for (int v = 0; v < VN; ++v) acc[r][v] = (float16)(0.f);

  for (int k = 0; k < K; ++k) {
    float16 bv[VN];
#pragma unroll
    for (int v = 0; v < VN; ++v) bv[v] = vload16(v, bp);
#pragma unroll
    for (int r = 0; r < RM; ++r) {
      const float16 av = (float16)(a[r]);
#pragma unroll
      for (int v = 0; v < VN; ++v) acc[r][v] = fma(av, bv[v], acc[r][v]);
    }
    a += RM;
    bp += ldbp;
  }

  C += offC + (long)b * strideC;
  const bool full = (m0 + RM <= M) && (ns == n0) && (n0 + NB <= N);
  if (full) {
#pragma unroll
    for (int r = 0; r < RM; ++r) {
      __global float* c = C + (long)(m0 + r) * ldc + n0;
#pragma unroll
      for (int v = 0; v < VN; ++v) {
        float16 o = alpha * acc[r][v];
        if (beta != 0.f) o = fma((float16)(beta), vload16(v, c), o);
        vstore16(o, v, c);
      }
    }
    return;
  }
#pragma unroll
  for (int r = 0; r < RM; ++r) {
    if (m0 + r >= M) break;
    __global float* c = C + (long)(m0 + r) * ldc;
#pragma unroll
    for (int v = 0; v < VN; ++v) {
      float t[16];
      vstore16(alpha * acc[r][v], 0, t);
      for (int j = 0; j < 16; ++j) {
        const int n = ns + v * 16 + j;
        if (n < n0 || n >= N) continue;
        c[n] = beta == 0.f ? t[j] : fma(beta, c[n], t[j]);
      }
    }
  }
}
