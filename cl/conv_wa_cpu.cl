// CPU-shaped 3x3 convolution onto small planes as a GEMM whose A operand is the weight tensor
// read in place: y (M x pixels) = A (M x 9Q) col (9Q x pixels), col from im2col_small (below). The out-channel kernel
// (cl/conv_ocvec_cpu.cl) packs the weights first, a pass over all of them (9.4 MB at 512
// channels) that cost as much as a 4 x 4 layer's arithmetic; here only the input is rearranged
// (im2col: 9 x its size, 1.2 MB for 512 channels of 4 x 4 at batch 4).
//
// Work-item: RM out channels (rows of A, broadcast) x 16 VB output pixels of one image (VB float16s
// of col per k), RM x VB float16 accumulators. Per k: VB float16 loads of col, RM broadcasts, RM VB
// FMAs.
// Every output sums its products in the order k = q * 9 + t from 0, as the out-channel and direct
// kernels do, so the results are the same bit for bit.
//   col: the columns of the input (N, 9Q, P), P = OH * OW a multiple of 16 (-DP), any stride;
//   w:   FLIP 0: the forward weight (M, Q, 3, 3), A(m, q*9 + t) = w[m][q][t];
//        FLIP 1: a forward weight (Q, M, 3, 3) for the input gradient, A(m, q*9 + t) = w[q][m][8 - t];
//   y:   (N, M, P).
// -DPFQ=n (FLIP only): prefetch the weights n in channels ahead (host/conv_wa_cpu.cpp says where).
#ifndef RM
#define RM 6
#endif
#ifndef P
#define P 16
#endif
#ifndef FLIP
#define FLIP 0
#endif
#ifndef VB
#define VB 1
#endif

// Work-item (row block, pixel block): row blocks fastest, so consecutive work-items on a thread
// read the same 16 columns of col (9Q x 64 bytes) from L2 while A streams.
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void conv3x3_wa(int M, int Q, __global const float* col, __global const float* w, __global float* y) {
  const int mb = get_global_id(0), pb = get_global_id(1);
  const int n = pb / (P / (16 * VB)), p0 = (pb % (P / (16 * VB))) * 16 * VB, m0 = mb * RM;
  __global const float* b = col + (long)n * Q * 9 * P + p0;
  // row r's offset in w (rows past M read row M - 1 and are not stored)
  long ro[RM];
#pragma unroll
  for (int r = 0; r < RM; ++r) ro[r] = (long)min(m0 + r, M - 1) * (FLIP ? 9 : Q * 9);
  float16 acc[RM][VB];
#pragma unroll
  for (int r = 0; r < RM; ++r)
#pragma unroll
    for (int v = 0; v < VB; ++v) acc[r][v] = (float16)(0.f);
  for (int q = 0; q < Q; ++q, b += 9 * P) {
    __global const float* wq = w + (long)q * (FLIP ? M * 9 : 9);
#if defined(PFQ) && FLIP
    {  // the rows of in channel q + PFQ (RM x 9 floats, M x 9 floats on): no hardware prefetcher
       // follows a jump of 18 KB per in channel
      __global const float* pf = w + (long)min(q + PFQ, Q - 1) * M * 9 + ro[0];
#pragma unroll
      for (int l = 0; l < RM * 9 + 16; l += 16) __builtin_prefetch(pf + l, 0, 3);
    }
#endif
#pragma unroll
    for (int t = 0; t < 9; ++t) {
      float16 bv[VB];
#pragma unroll
      for (int v = 0; v < VB; ++v) bv[v] = vload16(v, b + t * P);
#pragma unroll
      for (int r = 0; r < RM; ++r) {
        const float16 a = (float16)(wq[ro[r] + (FLIP ? 8 - t : t)]);
#pragma unroll
        for (int v = 0; v < VB; ++v) acc[r][v] = fma(a, bv[v], acc[r][v]);
      }
    }
  }
  __global float* out = y + ((long)n * M + m0) * P + p0;
#pragma unroll
  for (int r = 0; r < RM; ++r)
    if (m0 + r < M)
#pragma unroll
      for (int v = 0; v < VB; ++v) vstore16(acc[r][v], v, out + (long)r * P);
}

// col (N, 9Q, P) = the 3x3 columns of x (N, Q, IH, IW; zero pad PAD, stride S) for an OH x OWC
// output (P = OH * OWC): work-item (QC in channels, image), each plane and its 9 x P columns in cache
// (im2col_rows spends a work-item per output row, 4 floats at 4 x 4: 0.5 GB/s).
#ifndef IH
#define IH 4
#endif
#ifndef IW
#define IW 4
#endif
#ifndef PAD
#define PAD 1
#endif
#ifndef S
#define S 1
#endif
#ifndef OWC
#define OWC (IW + 2 * PAD - 2)
#endif
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void im2col_small(int Q, int QC, __global const float* x, __global float* col) {
  const int q0 = get_global_id(0) * QC, n = get_global_id(1), q1 = min(Q, q0 + QC);
  for (int q = q0; q < q1; ++q) {
    __global const float* xp = x + ((long)n * Q + q) * IH * IW;
    __global float* out = col + ((long)n * Q + q) * 9 * P;
#pragma unroll
    for (int t = 0; t < 9; ++t)
      for (int p = 0; p < P; ++p) {
        const int iy = S * (p / OWC) + t / 3 - PAD, ix = S * (p % OWC) + t % 3 - PAD;
        out[t * P + p] = iy >= 0 && iy < IH && ix >= 0 && ix < IW ? xp[iy * IW + ix] : 0.f;
      }
  }
}
