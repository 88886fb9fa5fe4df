// CPU-shaped Winograd F(2x2, 3x3) for stride-1 3x3 convolutions (cross-correlation), the shape of
// cl/gemm_cpu.cl: work-group size 1, no local memory, no barriers, float16 accumulators.
// Y = A^T [U (.) V] A per 2x2 output tile, with U = G g G^T (4x4 per (out, in) channel pair, from
// wino_weights) and V = B^T d B of the tile's 4x4 input patch d; 16 products per tile instead of
// 36, so a layer runs 2.25x fewer multiply-adds than the direct kernel (cl/conv_direct_cpu.cl).
//   B^T = [1 0 -1 0; 0 1 1 0; 0 -1 1 0; 0 1 0 -1], G = [1 0 0; .5 .5 .5; .5 -.5 .5; 0 0 1],
//   A^T = [1 1 1 0; 0 1 -1 -1].
// Input: the phase split of the zero-bordered input (phase_split in cl/conv_direct_cpu.cl), per
// plane 4 phases of PQ floats, phase (a, b)[i][k] = xpad[2i+a][2k+b] with row stride TWp = TW + 1:
// tile (ty, tx) reads rows ty, ty+1 and columns tx, tx+1 of each phase, so 16 adjacent tiles are
// one contiguous vector per (phase, row, column) offset.
// Work-item: a loop over jobs (one job = VT vectors of 16 tiles of one image, and a range of
// out-channel blocks of RO): transform the job's input into its scratch (V: 16 x C x TB), then
// per out-channel block 16 GEMMs (RO x C) x (C x TB) into scratch M, then the output transform.
// rowmode: vectors along tile rows (nvr per row; whole vectors store as vectors), otherwise they
// tile the flattened phase plane (small images; garbage lanes at tx == TW are not stored).
#ifndef RO
#define RO 6
#endif
#ifndef VT
#define VT 4
#endif
#define TB (16 * VT)  // tiles per job
#include "wino_gemm_cpu.cl"

// V = B^T d B for 16 adjacent tiles (one vector per xi = 4i + j) of one channel's phase planes
// at p (plane stride PQ, row stride TWp); STORE(xi, vector) writes it. (A macro: PoCL keeps arrays
// passed to a function in memory.)
#define WINO_INPUT_TRANSFORM(p, PQ, TWp, STORE)                                                  \
  {                                                                                              \
    float16 d_[4][4], t_[4][4];                                                                  \
    _Pragma("unroll") for (int r = 0; r < 4; ++r)                                                \
    _Pragma("unroll") for (int j = 0; j < 4; ++j)                                                \
      d_[r][j] = vload16(0, (p) + ((r & 1) * 2 + (j & 1)) * (PQ) + (r >> 1) * (TWp) + (j >> 1)); \
    _Pragma("unroll") for (int j = 0; j < 4; ++j) {                                              \
      t_[0][j] = d_[0][j] - d_[2][j];                                                            \
      t_[1][j] = d_[1][j] + d_[2][j];                                                            \
      t_[2][j] = d_[2][j] - d_[1][j];                                                            \
      t_[3][j] = d_[1][j] - d_[3][j];                                                            \
    }                                                                                            \
    _Pragma("unroll") for (int i = 0; i < 4; ++i) {                                              \
      STORE(i * 4 + 0, t_[i][0] - t_[i][2]);                                                     \
      STORE(i * 4 + 1, t_[i][1] + t_[i][2]);                                                     \
      STORE(i * 4 + 2, t_[i][2] - t_[i][1]);                                                     \
      STORE(i * 4 + 3, t_[i][1] - t_[i][3]);                                                     \
    }                                                                                            \
  }

// U[xi][ob][ci][r] = (G g G^T)[xi] for out channel oc = ob*RO + r (0 past OUTC), g the 3x3 kernel:
//   flip == 0: w is (OUTC, INC, 3, 3), g = w[oc][ci]
//   flip == 1: w is (INC, OUTC, 3, 3) (backward data), g = w[ci][oc] rotated by 180 degrees.
// Work-item (ob, ci).
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void wino_weights(int INC, int OUTC, int OBN, int flip, __global const float* w, __global float* up) {
  const int ob = get_global_id(0), ci = get_global_id(1);
  for (int r = 0; r < RO; ++r) {
    const int oc = ob * RO + r;
    float g[9];
    for (int t = 0; t < 9; ++t)
      g[t] = oc >= OUTC ? 0.f : flip ? w[((long)ci * OUTC + oc) * 9 + 8 - t] : w[((long)oc * INC + ci) * 9 + t];
    float tg[4][3];  // G g
    for (int j = 0; j < 3; ++j) {
      tg[0][j] = g[j];
      tg[1][j] = 0.5f * (g[j] + g[3 + j] + g[6 + j]);
      tg[2][j] = 0.5f * (g[j] - g[3 + j] + g[6 + j]);
      tg[3][j] = g[6 + j];
    }
    for (int i = 0; i < 4; ++i) {  // (G g) G^T
      const float u[4] = {tg[i][0], 0.5f * (tg[i][0] + tg[i][1] + tg[i][2]), 0.5f * (tg[i][0] - tg[i][1] + tg[i][2]),
                          tg[i][2]};
      for (int j = 0; j < 4; ++j) up[(((long)(i * 4 + j) * OBN + ob) * INC + ci) * RO + r] = u[j];
    }
  }
}

__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void wino_fwd(int C, int OUTC, int TH, int TW, int PQ, int nblk, int total, int OBN, int rowmode, int nvr, int nobg,
              __global const float* xq, __global const float* up, __global float* scratch, __global float* y) {
  const int item = get_global_id(0), nitems = get_global_size(0);
  const int TWp = TW + 1, H = 2 * TH, W = 2 * TW;
  __global float* vs = scratch + (long)item * (16 * C * TB + 16 * RO * TB);
  __global float* ms = vs + 16 * C * TB;
  for (int job = item; job < total; job += nitems) {
    const int obg = job % nobg, nb = job / nobg;
    const int n = nb / nblk, fb = nb - n * nblk;
    const int obs = (OBN * obg) / nobg, obe = (OBN * (obg + 1)) / nobg;
    int pos[VT], tys[VT], txs[VT];
#pragma unroll
    for (int h = 0; h < VT; ++h) {
      const int g = fb * VT + h;
      if (rowmode) {
        tys[h] = g / nvr, txs[h] = (g - tys[h] * nvr) * 16;
        pos[h] = tys[h] * TWp + txs[h];
      } else {
        pos[h] = g * 16, tys[h] = pos[h] / TWp, txs[h] = pos[h] - tys[h] * TWp;
      }
      if (tys[h] >= TH) pos[h] = 0;  // a vector past the last tile (not stored): read in bounds
    }
    // 1. input transform
    __global const float* xn = xq + (long)n * C * 4 * PQ;
    for (int ci = 0; ci < C; ++ci) {
      __global const float* xc = xn + (long)ci * 4 * PQ;
      // the next channel's lines: each (phase, row) stream is only TB + 1 floats long before the
      // next channel's plane, too short for the hardware prefetcher (c64 128^2 batch 18: 254-316
      // -> 269-346 GFLOP/s; prefetching the next job's lines during the GEMMs was slower)
      if (ci + 1 < C) {
        __global const float* xf = xc + 4 * PQ;
#pragma unroll
        for (int h = 0; h < VT; ++h)
#pragma unroll
          for (int q = 0; q < 8; ++q) {
            __builtin_prefetch(xf + pos[h] + (q >> 1) * PQ + (q & 1) * TWp, 0, 3);
            __builtin_prefetch(xf + pos[h] + (q >> 1) * PQ + (q & 1) * TWp + 16, 0, 3);
          }
      }
#pragma unroll
      for (int h = 0; h < VT; ++h) {
#define STORE_V(xi, v) vstore16((v), 0, vs + ((long)(xi) * C + ci) * TB + h * 16)
        WINO_INPUT_TRANSFORM(xc + pos[h], PQ, TWp, STORE_V)
#undef STORE_V
      }
    }
    // 2. per out-channel block: 16 GEMMs (RO x C) x (C x TB), then the output transform
    for (int ob = obs; ob < obe; ++ob) {
      for (int xi = 0; xi < 16; ++xi)
        wino_block_gemm(C, vs + (long)xi * C * TB, up + ((long)xi * OBN + ob) * C * RO, ms + (long)xi * RO * TB);
      // output transform
      const int ocn = min(RO, OUTC - ob * RO);
      for (int r = 0; r < ocn; ++r) {
        __global float* yo = y + ((long)n * OUTC + ob * RO + r) * H * W;
#pragma unroll
        for (int h = 0; h < VT; ++h) {
          float16 m[4][4];
#pragma unroll
          for (int i = 0; i < 4; ++i)
#pragma unroll
            for (int j = 0; j < 4; ++j) m[i][j] = vload16(h, ms + ((long)(i * 4 + j) * RO + r) * TB);
          float16 s[2][4];
#pragma unroll
          for (int j = 0; j < 4; ++j) {
            s[0][j] = m[0][j] + m[1][j] + m[2][j];
            s[1][j] = m[1][j] - m[2][j] - m[3][j];
          }
          const float16 q00 = s[0][0] + s[0][1] + s[0][2], q01 = s[0][1] - s[0][2] - s[0][3];
          const float16 q10 = s[1][0] + s[1][1] + s[1][2], q11 = s[1][1] - s[1][2] - s[1][3];
          int ty = tys[h], tx = txs[h];
          if (rowmode && tx + 16 <= TW && ty < TH) {
            __global float* yp = yo + (2 * ty) * W + 2 * tx;
            vstore16(SV_LO(q00, q01), 0, yp);
            vstore16(SV_HI(q00, q01), 1, yp);
            vstore16(SV_LO(q10, q11), 0, yp + W);
            vstore16(SV_HI(q10, q11), 1, yp + W);
          } else {
            float q[2][2][16];
            vstore16(q00, 0, q[0][0]);
            vstore16(q01, 0, q[0][1]);
            vstore16(q10, 0, q[1][0]);
            vstore16(q11, 0, q[1][1]);
            for (int l = 0; l < 16; ++l) {
              if (tx < TW && ty < TH) {
                __global float* yp = yo + (2 * ty) * W + 2 * tx;
                yp[0] = q[0][0][l];
                yp[1] = q[0][1][l];
                yp[W] = q[1][0][l];
                yp[W + 1] = q[1][1][l];
              }
              if (++tx == TWp && !rowmode) tx = 0, ++ty;
            }
          }
        }
      }
    }
  }
}

// ---- weight gradient: gw[o][c] = G^T M[o][c] G with M_xi[o][c] = sum over tiles t of
// GY_xi[o][t] V_xi[c][t], GY = A gy_t A^T (the adjoint of the output transform) and V = B^T d B,
// the 16 sums being one batched GEMM (host/conv_direct_cpu.cpp). Tiles t = (n - n0, ty, tx) of a
// chunk of images, dense (the host takes this path only when TW is a multiple of 16).

// V[xi][c][t] for the images n0 .. n0 + gridsize(1) - 1 from the phase split xq. Work-item (c, n).
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void wino_input_tiles(int C, int TH, int TW, int PQ, int n0, long T, __global const float* xq, __global float* V) {
  const int c = get_global_id(0), nl = get_global_id(1);
  const int TWp = TW + 1;
  __global const float* xc = xq + ((long)(n0 + nl) * C + c) * 4 * PQ;
  __global float* vo = V + (long)c * T + (long)nl * TH * TW;
  for (int ty = 0; ty < TH; ++ty)
    for (int tx = 0; tx < TW; tx += 16) {
      const int pos = ty * TWp + tx;
      __global float* o = vo + ty * TW + tx;
      const long XS = (long)C * T;  // xi stride
#define STORE_V(xi, v) vstore16((v), 0, o + (xi) * XS)
      WINO_INPUT_TRANSFORM(xc + pos, PQ, TWp, STORE_V)
#undef STORE_V
    }
}

// GY[xi][o][t] = (A g A^T)[xi], g the 2x2 tile of gy (N, O, 2TH, 2TW) at (2ty, 2tx), for the
// images n0 .. Work-item (o, n).
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void wino_grad_tiles(int O, int TH, int TW, int n0, long T, __global const float* gy, __global float* GY) {
  const int o = get_global_id(0), nl = get_global_id(1);
  const int W = 2 * TW;
  __global const float* gp = gy + ((long)(n0 + nl) * O + o) * 4 * TH * TW;
  __global float* go = GY + (long)o * T + (long)nl * TH * TW;
  const long XS = (long)O * T;
  for (int ty = 0; ty < TH; ++ty)
    for (int tx = 0; tx < TW; tx += 16) {
      float16 g[2][2];
#pragma unroll
      for (int a = 0; a < 2; ++a) {
        const float16 lo = vload16(0, gp + (2 * ty + a) * W + 2 * tx), hi = vload16(1, gp + (2 * ty + a) * W + 2 * tx);
        g[a][0] = (float16)(lo.even, hi.even);
        g[a][1] = (float16)(lo.odd, hi.odd);
      }
      float16 u[4][2];  // A g: rows (1 0), (1 1), (1 -1), (0 -1)
#pragma unroll
      for (int b = 0; b < 2; ++b) {
        u[0][b] = g[0][b];
        u[1][b] = g[0][b] + g[1][b];
        u[2][b] = g[0][b] - g[1][b];
        u[3][b] = -g[1][b];
      }
      __global float* q = go + ty * TW + tx;
#pragma unroll
      for (int i = 0; i < 4; ++i) {  // (A g) A^T
        vstore16(u[i][0], 0, q + (i * 4 + 0) * XS);
        vstore16(u[i][0] + u[i][1], 0, q + (i * 4 + 1) * XS);
        vstore16(u[i][0] - u[i][1], 0, q + (i * 4 + 2) * XS);
        vstore16(-u[i][1], 0, q + (i * 4 + 3) * XS);
      }
    }
}

// gw[o][c][3x3] = G^T M[.][o][c] G (M: 16 x O x C). Work-item (c, o).
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void wino_weight_grad_out(int O, int C, __global const float* M, __global float* gw) {
  const int c = get_global_id(0), o = get_global_id(1);
  float m[4][4];
  for (int xi = 0; xi < 16; ++xi) m[xi / 4][xi % 4] = M[((long)xi * O + o) * C + c];
  float t[3][4];  // G^T m: rows (1 .5 .5 0), (0 .5 -.5 0), (0 .5 .5 1)
  for (int j = 0; j < 4; ++j) {
    t[0][j] = m[0][j] + 0.5f * (m[1][j] + m[2][j]);
    t[1][j] = 0.5f * (m[1][j] - m[2][j]);
    t[2][j] = 0.5f * (m[1][j] + m[2][j]) + m[3][j];
  }
  __global float* out = gw + ((long)o * C + c) * 9;
  for (int i = 0; i < 3; ++i) {  // (G^T m) G
    out[i * 3 + 0] = t[i][0] + 0.5f * (t[i][1] + t[i][2]);
    out[i * 3 + 1] = 0.5f * (t[i][1] - t[i][2]);
    out[i * 3 + 2] = 0.5f * (t[i][1] + t[i][2]) + t[i][3];
  }
}
