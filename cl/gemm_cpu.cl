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
// KU: clang's first pass cannot unroll the K loop (builtin calls are convergent, so no remainder
// loop) and warns; the unrolling happens later, after PoCL inlines the builtins (4 x 12 FMAs in
// the loop of the 6 x 16 build's machine code), so that warning is silenced. Unrolling by hand
// instead (an inner loop of KU steps) measured 0.94-0.99 of this.
#pragma clang diagnostic ignored "-Wpass-failed"
#ifndef RM
#define RM 12
#endif
#ifndef VN
#define VN 2
#endif
#define NB (16 * VN)
#define PK 256  // k rows per packing work-item (one row / column block)
// The fused packing (gemm_micro) prefetches B this many rows ahead: each row of a work-item's run
// is a new page, which the hardware prefetchers do not follow. In-run alternation against no
// prefetch (bench_kernels, 3 runs, speed ratios, 2-core Zen 3): m32 n65536 k288 1.12-1.16, m64
// n65536 k576 0.98-1.12, m128 n65536 k1152 0.99-1.19, the rest 0.89-1.22 around 1 (noise); 4 and
// 16 rows ahead measured the same as 8.
#define PFD 8
#define PR 8    // k rows per packing work-item (all blocks)
// LPANEL: gemm_micro packs its B panels into __local memory, which PoCL's CPU driver keeps per
// thread, so a packed panel never leaves the core's cache (no write-back of packed copies).
#ifdef LPANEL
#define PSPACE __local
#else
#define PSPACE __global
#endif

// Ap[b][mb][k][r] = op(A)[mb*RM + r, k] (0 past M), mblocks row blocks.
// ta == 0: work-item (mb, kb) packs one row block over PK k's (RM row streams along k).
// ta == 1: work-item (0, kb) packs PR k's of all row blocks (contiguous reads along m).
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void pack_a(int ta, int M, int K, int mblocks, __global const float* A, long offA, int lda, long strideA,
            __global float* Ap) {
  const int kb = get_global_id(1), b = get_global_id(2);
  A += offA + (long)b * strideA;
  Ap += (long)b * mblocks * K * RM;
  if (!ta) {
    const int mb = get_global_id(0);
    __global float* out = Ap + (long)mb * K * RM;
    const int m0 = mb * RM, k1 = min(K, (kb + 1) * PK);
    if (m0 + RM <= M) {
      for (int k = kb * PK; k < k1; ++k) {
#pragma unroll
        for (int r = 0; r < RM; ++r) out[(long)k * RM + r] = A[(long)(m0 + r) * lda + k];
      }
    } else {
      for (int k = kb * PK; k < k1; ++k)
        for (int r = 0; r < RM; ++r) out[(long)k * RM + r] = m0 + r < M ? A[(long)(m0 + r) * lda + k] : 0.f;
    }
    return;
  }
  const int k1 = min(K, (kb + 1) * PR);
  for (int k = kb * PR; k < k1; ++k) {
    __global const float* src = A + (long)k * lda;
    for (int mb = 0; mb < mblocks; ++mb) {
      __global float* out = Ap + ((long)mb * K + k) * RM;
      const int m0 = mb * RM;
      if (m0 + RM <= M) {
#pragma unroll
        for (int r = 0; r < RM; ++r) out[r] = src[m0 + r];
      } else {
        for (int r = 0; r < RM; ++r) out[r] = m0 + r < M ? src[m0 + r] : 0.f;
      }
    }
  }
}

// Bp[b][nb][k][j] = op(B)[k, n0 + nb*NB + j] (0 past N), nblocks panels.
// tb == 0: work-item (0, kb) packs PR rows of all panels (contiguous reads along n).
// tb == 1: work-item (nb, kb) packs one panel over PK k's (NB column streams along k).
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void pack_b(int tb, int N, int K, int n0, int nblocks, __global const float* B, long offB, int ldb, long strideB,
            __global float* Bp) {
  const int kb = get_global_id(1), b = get_global_id(2);
  B += offB + (long)b * strideB;
  Bp += (long)b * nblocks * K * NB;
  if (!tb) {
    const int k1 = min(K, (kb + 1) * PR);
    for (int k = kb * PR; k < k1; ++k) {
      __global const float* src = B + (long)k * ldb;
      for (int nb = 0; nb < nblocks; ++nb) {
        __global float* out = Bp + ((long)nb * K + k) * NB;
        const int c0 = n0 + nb * NB;
        if (c0 + NB <= N) {
#pragma unroll
          for (int v = 0; v < VN; ++v) vstore16(vload16(0, src + c0 + 16 * v), v, out);
        } else {
          for (int j = 0; j < NB; ++j) out[j] = c0 + j < N ? src[c0 + j] : 0.f;
        }
      }
    }
    return;
  }
  const int nb = get_global_id(0);
  __global float* out = Bp + (long)nb * K * NB;
  const int c0 = n0 + nb * NB, k1 = min(K, (kb + 1) * PK);
  if (c0 + NB <= N) {
    for (int k = kb * PK; k < k1; ++k) {
      float t[NB];
#pragma unroll
      for (int j = 0; j < NB; ++j) t[j] = B[(long)(c0 + j) * ldb + k];
#pragma unroll
      for (int v = 0; v < VN; ++v) vstore16(vload16(v, t), v, out + (long)k * NB);
    }
  } else {
    for (int k = kb * PK; k < k1; ++k)
      for (int j = 0; j < NB; ++j) out[(long)k * NB + j] = c0 + j < N ? B[(long)(c0 + j) * ldb + k] : 0.f;
  }
}

// One k step of the micro-kernel: VN vectors of the B panel, RM broadcasts of the A panel.
#define GEMM_K_STEP                                                   \
  {                                                                   \
    float16 bv[VN];                                                   \
    _Pragma("unroll") for (int v = 0; v < VN; ++v) bv[v] = vload16(v, bp); \
    _Pragma("unroll") for (int r = 0; r < RM; ++r) {                  \
      const float16 av = (float16)(a[r]);                             \
      _Pragma("unroll") for (int v = 0; v < VN; ++v) acc[r][v] = fma(av, bv[v], acc[r][v]); \
    }                                                                 \
    a += RM;                                                          \
    bp += ldbp;                                                       \
  }

// C[b][m, n] = alpha * sum_k Ap * Bpanel + beta * C (beta == 0: C is not read).
// Work-item (i, nb, b) computes row blocks mb0 + i*mcount ... (+ mcount - 1) against panel nb.
// Panel nb covers the columns n0 = nbase + nb*NB ...; with shift != 0 (in-place B, N >= NB) the
// panel actually starts at ns = min(n0, N - NB) and is read at Bp + offBp + ns + k*ldbp; with
// shift == 0 it is read at Bp + offBp + b*strideBp + nb*panelB + k*ldbp (ldbp == NB).
// ctr != 0: C is stored transposed (element (m, n) at C[n*ldc + m]), for C^T = op(B)^T op(A)^T.
// packb != 0: the work-item first packs its own panel there from op(B) (tb, B, offB, ldb,
// strideB), so the panel is written and then reused from this core's cache.
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void gemm_micro(int M, int N, int K, float alpha, float beta,
                __global const float* Ap, long strideAp,
                PSPACE float* Bp, long offBp, long panelB, int ldbp, long strideBp, int shift, int nbase,
                __global float* C, long offC, int ldc, long strideC, int mb0, int mcount,
                int packb, int tb, __global const float* B, long offB, int ldb, long strideB,
                int pcount, int npanels, int ctr) {
  const int b = get_global_id(2);
  // fused: panels nbf .. nbf + pcount - 1 of this chunk, packed row by row (pcount*NB
  // contiguous floats of each row of B) so the reads stream; the run of row k + PFD is
  // prefetched while row k is copied.
  const int nbf = get_global_id(1) * pcount;
  const int pn = min(pcount, npanels - nbf);
  if (packb) {
    __global const float* src = B + offB + (long)b * strideB;
#ifdef LPANEL
    PSPACE float* dst = Bp;  // this work-item's own panels
#else
    PSPACE float* dst = Bp + offBp + (long)b * strideBp + (long)nbf * panelB;
#endif
    const int c0 = nbase + nbf * NB;
    if (c0 + pn * NB <= N && !tb) {
      for (int k = 0; k < K; ++k) {
        __global const float* row = src + (long)k * ldb + c0;
        if (k + PFD < K)
          for (int pi = 0; pi < pn * NB; pi += 16) __builtin_prefetch(row + (long)PFD * ldb + pi, 0, 3);
        for (int pi = 0; pi < pn; ++pi)
#pragma unroll
          for (int v = 0; v < VN; ++v)
            vstore16(vload16(0, row + pi * NB + 16 * v), v, dst + pi * panelB + (long)k * NB);
      }
    } else {
      for (int pi = 0; pi < pn; ++pi) {
        PSPACE float* bpw = dst + pi * panelB;
        const int n0 = c0 + pi * NB;
        if (n0 + NB <= N && tb) {
          for (int k = 0; k < K; ++k) {
            float t[NB];
#pragma unroll
            for (int j = 0; j < NB; ++j) t[j] = src[(long)(n0 + j) * ldb + k];
#pragma unroll
            for (int v = 0; v < VN; ++v) vstore16(vload16(v, t), v, bpw + (long)k * NB);
          }
        } else if (n0 + NB <= N) {  // a whole panel of a run that ends in the partial one
          for (int k = 0; k < K; ++k)
#pragma unroll
            for (int v = 0; v < VN; ++v) vstore16(vload16(0, src + (long)k * ldb + n0 + 16 * v), v, bpw + (long)k * NB);
        } else {
          for (int k = 0; k < K; ++k)
            for (int j = 0; j < NB; ++j)
              bpw[(long)k * NB + j] =
                  n0 + j < N ? (tb ? src[(long)(n0 + j) * ldb + k] : src[(long)k * ldb + n0 + j]) : 0.f;
        }
      }
    }
  }
  C += offC + (long)b * strideC;
  for (int pi = 0; pi < pn; ++pi) {
    const int nb = nbf + pi;
    const int n0 = nbase + nb * NB;
    const int ns = shift ? min(n0, N - NB) : n0;
#ifdef LPANEL
    PSPACE const float* bpw = Bp + (long)pi * panelB;
#else
    PSPACE const float* bpw = Bp + offBp + (long)b * strideBp + (shift ? (long)ns : (long)nb * panelB);
#endif
    const int mblocks = (M + RM - 1) / RM;
    const int mfirst = mb0 + get_global_id(0) * mcount;
    const int mlast = min(mblocks, mfirst + mcount);
    // this panel's C columns are whole vectors in place (C tiles can be prefetched and stored as rows)
    const bool cvec = ns == n0 && n0 + NB <= N && !ctr;
    for (int mb = mfirst; mb < mlast; ++mb) {
      const int m0 = mb * RM;
      __global const float* a = Ap + (long)b * strideAp + (long)mb * K * RM;
      PSPACE const float* bp = bpw;

      // C tiles come from memory (rows ldc apart): the first tile of a work-item is prefetched
      // (to L2) here, every later one a line at a time during the previous tile's K loop (below),
      // so the misses overlap FMAs instead of stalling the epilogue. 2048^3 on one thread: about
      // 118 -> 128 GFLOP/s (medians of 6 alternating runs).
      if (mb == mfirst && cvec && m0 + RM <= M) {
#pragma unroll
        for (int r = 0; r < RM; ++r) {
          __global const float* c = C + (long)(m0 + r) * ldc + n0;
#pragma unroll
          for (int v = 0; v < VN; ++v) __builtin_prefetch(c + 16 * v, 0, 2);
        }
      }
      float16 acc[RM][VN];
#pragma unroll
      for (int r = 0; r < RM; ++r)
#pragma unroll
        for (int v = 0; v < VN; ++v) acc[r][v] = (float16)(0.f);

      int k = 0;
      if (mb + 1 < mlast && cvec && m0 + 2 * RM <= M) {
        __global const float* cn = C + (long)(m0 + RM) * ldc + n0;
        const int step = clamp(K / (RM * VN), 1, 16);
        for (int pf = 0; pf < RM * VN && k + step <= K; ++pf) {
          __builtin_prefetch(cn + (long)(pf / VN) * ldc + (pf % VN) * 16, 0, 2);
          for (int kk = 0; kk < step; ++kk, ++k) GEMM_K_STEP
        }
      }
#ifdef KU  // unrolled KU times (host/gemm_cpu.cpp says where)
// (the warning of clang's first pass is silenced at the top of this file)
#pragma unroll KU
#endif
      for (; k < K; ++k) GEMM_K_STEP

      if (cvec && m0 + RM <= M) {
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
        continue;
      }
#pragma unroll
      for (int r = 0; r < RM; ++r) {
        if (m0 + r >= M) break;
#pragma unroll
        for (int v = 0; v < VN; ++v) {
          float t[16];
          vstore16(alpha * acc[r][v], 0, t);
          for (int j = 0; j < 16; ++j) {
            const int n = ns + v * 16 + j;
            if (n < n0 || n >= N) continue;
            // ctr: this is the transposed problem, C[n][m] holds element (m, n)
            const long idx = ctr ? (long)n * ldc + (m0 + r) : (long)(m0 + r) * ldc + n;
            C[idx] = beta == 0.f ? t[j] : fma(beta, C[idx], t[j]);
          }
        }
      }
    }
  }
}

#undef GEMM_K_STEP

// Split-K epilogue: C[m, n] = sum_s P[s][m][n] + beta * C[m, n] (P is S x M x N, contiguous);
// work-item (row m, 16-column block j), partials added in order s = 0 .. S-1.
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void sum_partials(int M, int N, int S, __global const float* P, float beta, __global float* C, long offC, int ldc) {
  const int m = get_global_id(0), n0 = get_global_id(1) * 16;
  const long MN = (long)M * N;
  __global const float* p = P + (long)m * N + n0;
  __global float* c = C + offC + (long)m * ldc + n0;
  if (n0 + 16 <= N) {
    float16 acc = vload16(0, p);
    for (int s = 1; s < S; ++s) acc += vload16(0, p + s * MN);
    if (beta != 0.f) acc = fma((float16)(beta), vload16(0, c), acc);
    vstore16(acc, 0, c);
    return;
  }
  for (int j = 0; n0 + j < N; ++j) {
    float acc = p[j];
    for (int s = 1; s < S; ++s) acc += p[j + s * MN];
    c[j] = beta != 0.f ? fma(beta, c[j], acc) : acc;
  }
}
