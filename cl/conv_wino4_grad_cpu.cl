// CPU-shaped Winograd F(4x4, 3x3) weight gradient of a stride-1 3x3 convolution: work-group size
// 1, no local memory, no barriers, float16 accumulators. With the matrices of cl/conv_wino4_cpu.cl
// (Y = A^T [sum_c U_oc (.) V_c] A per 4x4 output tile, U = G g G^T, V = B^T d B):
//   gw[o][c] = G^T M[o][c] G,  M_xi[o][c] = sum over tiles t of GY_xi[o][t] V_xi[c][t],
// GY = A gy_t A^T (the adjoint of the output transform, 6x6 from the tile's 4x4 gradient): 36
// products per tile and channel pair, 4x fewer multiply-adds than the direct kernel.
// The input comes channels-last (to_channels_last), so its transform works on 16 in channels in
// the lanes of one tile, writing the job's V[xi][t][c] with the channels contiguous; the output
// gradient's transform works on 16 tiles in the lanes of one out channel, straight from gy, and
// writes GY[xi][o][t]. M_xi (O x C) is then an outer-product GEMM over the job's tiles (RO out
// channels broadcast x 16 in channels in lanes), accumulated per range of jobs in a partial M of
// its own (no atomics: wino4_grad_out sums the ranges' partials in a fixed order).
#ifndef RO
#define RO 6
#endif

#include "wino4_transforms_cpu.cl"
#include "stream_store.cl"

// (o0 .. o5) = A (g0 .. g3), A = [1 0 0 0; 1 1 1 1; 1 -1 1 -1; 1 2 4 8; 1 -2 4 -8; 0 0 0 1]
#define WINO4G_A(g0, g1, g2, g3, o0, o1, o2, o3, o4, o5) \
  {                                                      \
    const float16 e_ = (g0) + (g2), f_ = (g1) + (g3);     \
    const float16 p_ = fma(4.f, g2, g0), q_ = fma(8.f, g3, 2.f * (g1)); \
    o0 = (g0);                                           \
    o1 = e_ + f_;                                        \
    o2 = e_ - f_;                                        \
    o3 = p_ + q_;                                        \
    o4 = p_ - q_;                                        \
    o5 = (g3);                                           \
  }

// 8 x 8 transpose of rows r[0..7] (float8) in place: the AVX unpack / shufps / perm2f128 steps
// (clang's __builtin_shufflevector: PoCL's shuffle2 came out as dozens of blends)
#define SHUF(a, b, ...) __builtin_shufflevector(a, b, __VA_ARGS__)
#define TRANSPOSE8(r)                                                         \
  {                                                                           \
    float8 t_[8], u_[8];                                                      \
    _Pragma("unroll") for (int k = 0; k < 4; ++k) {                           \
      t_[2 * k] = SHUF(r[2 * k], r[2 * k + 1], 0, 8, 1, 9, 4, 12, 5, 13);      \
      t_[2 * k + 1] = SHUF(r[2 * k], r[2 * k + 1], 2, 10, 3, 11, 6, 14, 7, 15); \
    }                                                                         \
    _Pragma("unroll") for (int k = 0; k < 2; ++k) {                           \
      u_[4 * k] = SHUF(t_[4 * k], t_[4 * k + 2], 0, 1, 8, 9, 4, 5, 12, 13);     \
      u_[4 * k + 1] = SHUF(t_[4 * k], t_[4 * k + 2], 2, 3, 10, 11, 6, 7, 14, 15); \
      u_[4 * k + 2] = SHUF(t_[4 * k + 1], t_[4 * k + 3], 0, 1, 8, 9, 4, 5, 12, 13); \
      u_[4 * k + 3] = SHUF(t_[4 * k + 1], t_[4 * k + 3], 2, 3, 10, 11, 6, 7, 14, 15); \
    }                                                                         \
    _Pragma("unroll") for (int k = 0; k < 4; ++k) {                           \
      r[k] = SHUF(u_[k], u_[k + 4], 0, 1, 2, 3, 8, 9, 10, 11);                \
      r[k + 4] = SHUF(u_[k], u_[k + 4], 4, 5, 6, 7, 12, 13, 14, 15);          \
    }                                                                         \
  }

// dst[n][yy][xx][c] (PH x PW pixels of CP channels) = src[n][c][yy - off][xx - off] (planes of
// SH x SW), 0 outside the plane and for c >= C. Work-item (yy, n, group of 16 channels): per 8
// pixels two 8 x 8 transposes in registers (channels c0 .. c0 + 7 and c0 + 8 .. c0 + 15).
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void to_channels_last(int C, int SH, int SW, int off, int PH, int PW, int CP, __global const float* src,
                      __global float* dst, int nt) {
  const int yy = get_global_id(0), n = get_global_id(1), c0 = 16 * get_global_id(2);
  const int sy = yy - off;
  const bool row = sy >= 0 && sy < SH;
  __global float* d = dst + ((long)n * PH + yy) * PW * CP + c0;
  __global const float* s0 = src + (((long)n * C + c0) * SH + sy) * SW;
  const long cs = (long)SH * SW;  // channel stride
  const bool full = row && c0 + 16 <= C;
  nt = nt && ((ulong)dst & 63) == 0;
  for (int x0 = 0; x0 < PW; x0 += 8) {
    const int sx0 = x0 - off;
    float8 r[2][8];
    if (full && sx0 >= 0 && sx0 + 8 <= SW) {
#pragma unroll
      for (int h = 0; h < 2; ++h)
#pragma unroll
        for (int l = 0; l < 8; ++l) r[h][l] = vload8(0, s0 + (8 * h + l) * cs + sx0);
    } else {
      for (int h = 0; h < 2; ++h)
        for (int l = 0; l < 8; ++l) {
          __global const float* s = s0 + (8 * h + l) * cs;
          float v[8];
          for (int j = 0; j < 8; ++j)
            v[j] = row && c0 + 8 * h + l < C && sx0 + j >= 0 && sx0 + j < SW ? s[sx0 + j] : 0.f;
          r[h][l] = vload8(0, v);
        }
    }
    TRANSPOSE8(r[0])
    TRANSPOSE8(r[1])
    if (x0 + 8 <= PW && nt) {  // each pixel's 16 channels one whole line (dst 64-byte aligned)
#pragma unroll
      for (int j = 0; j < 8; ++j) NT_STORE16(((float16)(r[0][j], r[1][j])), d + (long)(x0 + j) * CP);
    } else if (x0 + 8 <= PW) {
#pragma unroll
      for (int j = 0; j < 8; ++j) {
        vstore8(r[0][j], 0, d + (long)(x0 + j) * CP);
        vstore8(r[1][j], 0, d + (long)(x0 + j) * CP + 8);
      }
    } else {
      for (int j = 0; x0 + j < PW; ++j) {
        vstore8(r[0][j], 0, d + (long)(x0 + j) * CP);
        vstore8(r[1][j], 0, d + (long)(x0 + j) * CP + 8);
      }
    }
  }
  if (nt) NT_FENCE();
}

// Per job (TB consecutive tiles t of the flattened (image, tile row, tile column) order, TB a
// multiple of 16): the transforms into the work-item's scratch, V[xi][tl][CP] (16 in channels in
// the lanes of one tile, from xT: the zero-bordered input channels-last, (4TH + 2) x (4TW + 2)
// pixels of CP channels) and GY[xi][o][tl] (16 tiles in the lanes of one out channel, straight
// from gy (N, O, 4TH, 4TW): 4 tiles of a tile row per quarter vector, TW a multiple of 4); then per
// xi, per block of RO out channels and 16 in channels, M_xi += GY_xi V_xi over the job's tiles.
// The jobs fall in NR ranges [r J / NR, (r + 1) J / NR), each summed into its own partial M (36
// x OGP x CP; OGP = OG rounded up to RO, the rows past OG zero) at mpart + (og NR + r) 36 OGP CP,
// so the sums do not depend on how many work-items there are. Work-item (og, ti) = og * NI + ti:
// the out channels og * OG .. + OG - 1 (more than one group only where there are few ranges) of
// the ranges [ti NR / NI, (ti + 1) NR / NI).
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void wino4_grad(int O, int CP, int OG, int OGP, int NR, int NI, int TH, int TW, long T, int TB, int njobs,
                __global const float* xT, __global const float* gy, __global float* scratch, __global float* mpart) {
  const int item = get_global_id(0), og = item / NI, ti = item - og * NI;
  const int r0 = (int)((long)NR * ti / NI), r1 = (int)((long)NR * (ti + 1) / NI);
  const int PW = 4 * TW + 2, W = 4 * TW, tpi = TH * TW;
  const long HW = (long)16 * tpi;
  const int o0 = og * OG, on = min(OG, O - o0);  // this group's out channels
  const long xis = (long)TB * CP, gis = (long)OGP * TB;  // xi strides of V and GY
  __global float* vs = scratch + (long)item * 36 * (xis + gis);
  __global float* gs = vs + 36 * xis;
  for (int xi = 0; xi < 36; ++xi)  // rows of GY past the group's out channels: zero
    for (int o = on; o < OGP; ++o)
      for (int tl = 0; tl < TB; tl += 16) vstore16((float16)0.f, 0, gs + xi * gis + (long)o * TB + tl);
  for (int rg = r0; rg < r1; ++rg) {
    const int j0 = (int)((long)njobs * rg / NR), j1 = (int)((long)njobs * (rg + 1) / NR);
    __global float* m = mpart + ((long)og * NR + rg) * 36 * OGP * CP;
    for (int job = j0; job < j1; ++job) {
      const long t0 = (long)job * TB;
      const int nt = (int)min((long)TB, T - t0);
      // 1. V = B^T d B, 16 in channels at a time: per column j of the patch B^T d[:, j], then rows
      for (int tl = 0; tl < nt; ++tl) {
        const long t = t0 + tl;
        const int n = (int)(t / tpi), r = (int)(t - (long)n * tpi);
        const int ty = r / TW, tx = r - ty * TW;
        __global const float* px = xT + (((long)n * (4 * TH + 2) + 4 * ty) * PW + 4 * tx) * CP;
        for (int cb = 0; cb < CP; cb += 16) {
          float16 s[6][6];
#pragma unroll
          for (int j = 0; j < 6; ++j) {
            float16 d[6];
#pragma unroll
            for (int i = 0; i < 6; ++i) d[i] = vload16(0, px + ((long)i * PW + j) * CP + cb);
            WINO4_BT(d[0], d[1], d[2], d[3], d[4], d[5], s[0][j], s[1][j], s[2][j], s[3][j], s[4][j], s[5][j])
          }
          __global float* vo = vs + (long)tl * CP + cb;
#pragma unroll
          for (int i = 0; i < 6; ++i) {
            float16 o[6];
            WINO4_BT(s[i][0], s[i][1], s[i][2], s[i][3], s[i][4], s[i][5], o[0], o[1], o[2], o[3], o[4], o[5])
#pragma unroll
            for (int j = 0; j < 6; ++j) vstore16(o[j], 0, vo + (i * 6 + j) * xis);
          }
        }
      }
      // 2. GY = A g A^T, 16 tiles at a time (quarters past T: zero)
      for (int tl = 0; tl < nt; tl += 16) {
        long qoff[4];
        bool qin[4];
#pragma unroll
        for (int q = 0; q < 4; ++q) {
          const long t = t0 + tl + 4 * q;
          qin[q] = t < T;
          const int n = qin[q] ? (int)(t / tpi) : 0, r = (int)(t - (long)n * tpi) * qin[q];
          const int ty = r / TW, tx = r - ty * TW;
          qoff[q] = (long)n * O * HW + (4 * ty) * W + 4 * tx;
        }
        for (int ol = 0; ol < on; ++ol) {
          __global const float* go = gy + (long)(o0 + ol) * HW;
          float16 g[4][4];  // [row][column] of the 16 tiles' 4 x 4 gradients
#pragma unroll
          for (int i = 0; i < 4; ++i) {
            float16 u[4];
#pragma unroll
            for (int q = 0; q < 4; ++q) u[q] = qin[q] ? vload16(0, go + qoff[q] + i * W) : (float16)0.f;
            const float16 e01 = (float16)(u[0].even, u[1].even), e23 = (float16)(u[2].even, u[3].even);
            const float16 o01 = (float16)(u[0].odd, u[1].odd), o23 = (float16)(u[2].odd, u[3].odd);
            g[i][0] = (float16)(e01.even, e23.even);
            g[i][1] = (float16)(o01.even, o23.even);
            g[i][2] = (float16)(e01.odd, e23.odd);
            g[i][3] = (float16)(o01.odd, o23.odd);
          }
          float16 s[6][4];
#pragma unroll
          for (int j = 0; j < 4; ++j)
            WINO4G_A(g[0][j], g[1][j], g[2][j], g[3][j], s[0][j], s[1][j], s[2][j], s[3][j], s[4][j], s[5][j])
          __global float* gsp = gs + (long)ol * TB + tl;
#pragma unroll
          for (int i = 0; i < 6; ++i) {
            float16 o[6];
            WINO4G_A(s[i][0], s[i][1], s[i][2], s[i][3], o[0], o[1], o[2], o[3], o[4], o[5])
#pragma unroll
            for (int j = 0; j < 6; ++j) vstore16(o[j], 0, gsp + (i * 6 + j) * gis);
          }
        }
      }
      // 3. M_xi[o][c] += sum over tl of GY_xi[o][tl] V_xi[tl][c]
      for (int xi = 0; xi < 36; ++xi) {
        __global const float* vx = vs + xi * xis;
        __global const float* gx = gs + xi * gis;
        __global float* mx = m + (long)xi * OGP * CP;
        for (int ob = 0; ob < OGP; ob += RO)
          for (int cb = 0; cb < CP; cb += 16) {
            float16 acc[RO];
#pragma unroll
            for (int r = 0; r < RO; ++r) acc[r] = job == j0 ? (float16)0.f : vload16(0, mx + (long)(ob + r) * CP + cb);
            __global const float* vp = vx + cb;
            __global const float* gp = gx + (long)ob * TB;
            for (int tl = 0; tl < nt; ++tl) {
              const float16 v = vload16(0, vp);
#pragma unroll
              for (int r = 0; r < RO; ++r) acc[r] = fma((float16)(gp[r * TB]), v, acc[r]);
              vp += CP;
              ++gp;
            }
#pragma unroll
            for (int r = 0; r < RO; ++r) vstore16(acc[r], 0, mx + (long)(ob + r) * CP + cb);
          }
      }
    }
  }
}

// gw[o][c][3x3] = G^T (sum over the NR partial M[.][o][c] of o's group) G. Work-item (16 in
// channels, o).
//   G^T = [1/4 -1/6 -1/6 1/24 1/24 0; 0 -1/6 1/6 1/12 -1/12 0; 0 -1/6 -1/6 1/6 1/6 1]
#define WINO4G_GT(m0, m1, m2, m3, m4, m5, o0, o1, o2)                           \
  {                                                                             \
    o0 = 0.25f * (m0) - ((m1) + (m2)) * (1.f / 6) + ((m3) + (m4)) * (1.f / 24); \
    o1 = ((m2) - (m1)) * (1.f / 6) + ((m3) - (m4)) * (1.f / 12);                \
    o2 = ((m3) + (m4)) * (1.f / 6) - ((m1) + (m2)) * (1.f / 6) + (m5);          \
  }
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void wino4_grad_out(int O, int C, int CP, int OG, int OGP, int NR, __global const float* mpart, __global float* gw) {
  const int c0 = 16 * get_global_id(0), o = get_global_id(1), og = o / OG, ol = o - og * OG;
  float16 m[6][6];
  for (int xi = 0; xi < 36; ++xi) {
    float16 s = 0.f;
    for (int i = og * NR; i < (og + 1) * NR; ++i) s += vload16(0, mpart + (((long)i * 36 + xi) * OGP + ol) * CP + c0);
    m[xi / 6][xi % 6] = s;
  }
  float16 t[3][6], q[9];  // G^T m, then (G^T m) G
  for (int j = 0; j < 6; ++j) WINO4G_GT(m[0][j], m[1][j], m[2][j], m[3][j], m[4][j], m[5][j], t[0][j], t[1][j], t[2][j])
  for (int i = 0; i < 3; ++i)
    WINO4G_GT(t[i][0], t[i][1], t[i][2], t[i][3], t[i][4], t[i][5], q[i * 3 + 0], q[i * 3 + 1], q[i * 3 + 2])
  float lanes[9][16];
  for (int k = 0; k < 9; ++k) vstore16(q[k], 0, lanes[k]);
  __global float* out = gw + ((long)o * C + c0) * 9;
  for (int l = 0; l < 16 && c0 + l < C; ++l)
    for (int k = 0; k < 9; ++k) out[l * 9 + k] = lanes[k][l];
}
