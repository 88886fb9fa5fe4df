// CPU-shaped Winograd F(4x4, 3x3) for stride-1 3x3 convolutions (cross-correlation), the shape of
// cl/conv_wino_cpu.cl (F(2x2, 3x3)): work-group size 1, no local memory, no barriers, float16
// accumulators. Y = A^T [U (.) V] A per 4x4 output tile, U = G g G^T (6x6 per (out, in) channel
// pair, from wino4_weights), V = B^T d B of the tile's 6x6 input patch d: 36 products per 16
// outputs, 4x fewer multiply-adds than the direct kernel (F(2x2): 2.25x). Points 0, 1, -1, 2, -2:
//   B^T = [4 0 -5 0 1 0; 0 -4 -4 1 1 0; 0 4 -4 -1 1 0; 0 -2 -1 2 1 0; 0 2 -1 -2 1 0; 0 4 0 -5 0 1]
//   G = [1/4 0 0; -1/6 -1/6 -1/6; -1/6 1/6 -1/6; 1/24 1/12 1/6; 1/24 -1/12 1/6; 0 0 1]
//   A^T = [1 1 1 1 1 0; 0 1 -1 2 -2 0; 0 1 1 4 4 0; 0 1 -1 8 -8 1]
// Input: phase_split4 of the zero-bordered input, per plane 16 phase planes of PQ floats with
// row stride TW: phase (a, b)[i][k] = xpad[4i+a][4k+b] (plane 4a+b) for k < TW, and the column
// k = TW apart at EOFF + i. Tile (ty, tx) reads rows ty, ty+1 and columns tx, tx+1 of each phase,
// so 16 consecutive tiles of the flattened tile plane (ty * TW + tx) are one contiguous vector per
// (phase, row, column) offset, with no lanes lost at row ends; the lanes at tx = TW - 1 of the
// column-offset-1 reads (the patch's columns 4 and 5) take their value from the apart column.
// -DRAW=1 / 2: the input is read in place instead (zero pad 1; TW a multiple of 16, or 8 with two
// tile rows per vector; see the input transform below).
// Work-item: a loop over jobs (one job = VT vectors of 16 tiles of one image and a range of
// out-channel blocks of RO): transform the job's input into its scratch (V: 36 x C x TB); per chunk
// of OBC out-channel blocks, per xi and block one GEMM (RO x C) x (C x TB) into scratch M (36 x OBC
// x RO x TB; xi outermost, so V_xi stays in L1 across the blocks), then the chunk's output
// transform. Outputs are stored 4 tiles (16 floats of one output row) at a time when TW is a
// multiple of 4, one tile at a time otherwise.
#define EOFF(TH, TW) (((TH) + 1) * (TW) + 16)  // the apart column (after the over-read slack)
#ifndef RO
#define RO 6
#endif
#ifndef VT
#define VT 1
#endif
#define TB (16 * VT)  // tiles per job
#include "wino_gemm_cpu.cl"
#include "wino4_transforms_cpu.cl"
#include "stream_store.cl"

// pairs: (a0 a1 b0 b1 a2 a3 b2 b3 ..), from lane 8 on for P1 (SV_LO / SV_HI: cl/wino_gemm_cpu.cl)
#define SV_P0(a, b) __builtin_shufflevector(a, b, 0, 1, 16, 17, 2, 3, 18, 19, 4, 5, 20, 21, 6, 7, 22, 23)
#define SV_P1(a, b) __builtin_shufflevector(a, b, 8, 9, 24, 25, 10, 11, 26, 27, 12, 13, 28, 29, 14, 15, 30, 31)
// (o0 .. o3) = A^T (m0 .. m5)
#define WINO4_AT(m0, m1, m2, m3, m4, m5, o0, o1, o2, o3) \
  {                                                     \
    const float16 a_ = m1 + m2, b_ = m1 - m2;           \
    const float16 c_ = m3 + m4, e_ = m3 - m4;           \
    o0 = m0 + a_ + c_;                                  \
    o1 = fma(2.f, e_, b_);                              \
    o2 = fma(4.f, c_, a_);                              \
    o3 = fma(8.f, e_, b_) + m5;                         \
  }

// Stride 1, F(4x4): dst[plane] = the 16 phase planes of src[plane] (H x W, see above), rows
// i < PH = TH + 1 of Wq = TW columns, the column Wq at EOFF, the rest zero. Work-item (plane, row
// phase a): the four column phases b from one read of 64 floats of each row (split by lane mod
// 4); lanes past the row's end are masked, lanes past Wq spill into the next phase row (written
// after) or the zeroed slack of the plane.
#define PHASE_QUAD(k)                                         \
  for (int b = 0; b < 4; ++b) {                               \
    const int x = 4 * (k) - pad + b;                          \
    d0[b * PQ + i * Wq + (k)] = x >= 0 && x < W ? s[x] : 0.f; \
  }
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void phase_split4(int H, int W, int pad, int PH, int Wq, int PQ, __global const float* src, __global float* dst) {
  const long plane = get_global_id(0), end = get_global_size(0) * H * W;  // floats of src in all
  const int a = get_global_id(1);
  const int eoff = EOFF(PH - 1, Wq);
  __global float* d0 = dst + (plane * 16 + 4 * a) * PQ;  // phases (a, b) at d0 + b * PQ
  const int16 lane4 = 4 * (int16)(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  for (int i = 0; i < PH; ++i) {
    const int sy = 4 * i + a - pad;
    if (sy < 0 || sy >= H) {
      for (int b = 0; b < 4; ++b) {
        for (int k = 0; k < Wq; ++k) d0[b * PQ + i * Wq + k] = 0.f;
        d0[b * PQ + eoff + i] = 0.f;
      }
      continue;
    }
    const long row = (plane * H + sy) * W;
    __global const float* s = src + row;
    int k = 0;
    for (; 4 * k - pad < 0; ++k) PHASE_QUAD(k)  // columns left of the image
    // blocks of 16 outputs per phase from s[4k - pad .. 4k - pad + 63], read in bounds of src
    for (; k < Wq && row + 4 * k - pad + 64 <= end; k += 16) {
      __global const float* p = s + 4 * k - pad;
      const float16 u0 = vload16(0, p), u1 = vload16(1, p), u2 = vload16(2, p), u3 = vload16(3, p);
      const float16 e01 = (float16)(u0.even, u1.even), e23 = (float16)(u2.even, u3.even);
      const float16 o01 = (float16)(u0.odd, u1.odd), o23 = (float16)(u2.odd, u3.odd);
      const int16 x0 = lane4 + (4 * k - pad);  // source column of phase 0's lanes
      __global float* r = d0 + i * Wq + k;
      vstore16(select((float16)(e01.even, e23.even), 0.f, x0 >= W), 0, r);
      vstore16(select((float16)(o01.even, o23.even), 0.f, x0 + 1 >= W), 0, r + PQ);
      vstore16(select((float16)(e01.odd, e23.odd), 0.f, x0 + 2 >= W), 0, r + 2 * PQ);
      vstore16(select((float16)(o01.odd, o23.odd), 0.f, x0 + 3 >= W), 0, r + 3 * PQ);
    }
    for (; k < Wq; ++k) PHASE_QUAD(k)
    for (int b = 0; b < 4; ++b) {  // the apart column k = Wq
      const int x = 4 * Wq - pad + b;
      d0[b * PQ + eoff + i] = x < W ? s[x] : 0.f;
    }
  }
  for (int b = 0; b < 4; ++b) {
    for (int i = PH * Wq; i < eoff; ++i) d0[b * PQ + i] = 0.f;
    for (int i = eoff + PH; i < PQ; ++i) d0[b * PQ + i] = 0.f;
  }
}

// (o0 .. o5) = G (g0, g1, g2)
#define WINO4_G(g0, g1, g2, o)                                       \
  {                                                                  \
    o[0] = 0.25f * (g0);                                             \
    o[1] = ((g0) + (g1) + (g2)) * (-1.f / 6);                        \
    o[2] = ((g0) - (g1) + (g2)) * (-1.f / 6);                        \
    o[3] = (g0) * (1.f / 24) + (g1) * (1.f / 12) + (g2) * (1.f / 6); \
    o[4] = (g0) * (1.f / 24) - (g1) * (1.f / 12) + (g2) * (1.f / 6); \
    o[5] = (g2);                                                     \
  }
// U[xi][ob][ci][r] = (G g G^T)[xi] for out channel oc = ob*RO + r (0 past OUTC), g the 3x3 kernel:
//   flip == 0: w is (OUTC, INC, 3, 3), g = w[oc][ci]
//   flip == 1: w is (INC, OUTC, 3, 3) (backward data), g = w[ci][oc] rotated by 180 degrees.
// Work-item (in channels c0 .. c0 + 7, ob): the transform in float8 lanes (in channels), each
// xi's 8 x RO results written as one contiguous run.
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void wino4_weights(int INC, int OUTC, int OBN, int flip, __global const float* w, __global float* up) {
  const int c0 = 8 * get_global_id(0), ob = get_global_id(1);
  const int nc = min(8, INC - c0);
  float8 u[36][RO];
  for (int r = 0; r < RO; ++r) {
    const int oc = ob * RO + r;
    float8 g[9];
    for (int t = 0; t < 9; ++t) {
      float gl[8];
      for (int l = 0; l < 8; ++l) {
        const int ci = min(c0 + l, INC - 1);
        gl[l] = oc >= OUTC ? 0.f : flip ? w[((long)ci * OUTC + oc) * 9 + 8 - t] : w[((long)oc * INC + ci) * 9 + t];
      }
      g[t] = vload8(0, gl);
    }
    float8 tg[3][6];  // column j of G g
    for (int j = 0; j < 3; ++j) WINO4_G(g[j], g[3 + j], g[6 + j], tg[j])
    for (int i = 0; i < 6; ++i) {  // (G g) G^T
      float8 v[6];
      WINO4_G(tg[0][i], tg[1][i], tg[2][i], v)
      for (int j = 0; j < 6; ++j) u[i * 6 + j][r] = v[j];
    }
  }
  for (int xi = 0; xi < 36; ++xi) {
    float run[8 * RO];
    for (int r = 0; r < RO; ++r) {
      float lanes[8];
      vstore8(u[xi][r], 0, lanes);
      for (int l = 0; l < 8; ++l) run[l * RO + r] = lanes[l];
    }
    __global float* o = up + (((long)xi * OBN + ob) * INC + c0) * RO;
    if (nc == 8)
      for (int q = 0; q < RO; ++q) vstore8(vload8(q, run), q, o);
    else
      for (int q = 0; q < nc * RO; ++q) o[q] = run[q];
  }
}

__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void wino4_fwd(int C, int OUTC, int TH, int TW, int PQ, int nblk, int total, int OBN, int nobg, int OBC,
                __global const float* xq, __global const float* up, __global float* scratch, __global float* y,
                int nt) {
  const int item = get_global_id(0), nitems = get_global_size(0);
  nt = nt && ((ulong)y & 63) == 0;
  const int H = 4 * TH, W = 4 * TW, T = TH * TW, eoff = EOFF(TH, TW);
  const int16 lane = (int16)(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  __global float* vs = scratch + (long)item * (36 * C * TB + 36 * OBC * RO * TB);
  __global float* ms = vs + 36 * C * TB;
  for (int job = item; job < total; job += nitems) {
    const int obg = job % nobg, nb = job / nobg;
    const int n = nb / nblk, fb = nb - n * nblk;
    const int obs = (OBN * obg) / nobg, obe = (OBN * (obg + 1)) / nobg;
    int pos[VT], fx[VT], fy[VT], fn[VT];
#pragma unroll
    for (int h = 0; h < VT; ++h) {
      pos[h] = (fb * VT + h) * 16;
      if (pos[h] >= T) pos[h] = 0;  // a vector past the last tile (not stored): read in bounds
      fy[h] = pos[h] / TW, fx[h] = TW - 1 - (pos[h] - fy[h] * TW);  // first lane at tx = TW - 1
      fn[h] = min(16, T - pos[h]);                                   // lanes of real tiles
    }
#ifdef RAW
    // 1. input transform from the raw input (pad 1; RAW 1: TW a multiple of 16, so a vector's tiles
    // share their tile row; RAW 2 below): per patch row the 64 columns from 4 tx0 split by column mod 4 (patch
    // columns 1 .. 4), columns 0 and 5 the vectors of columns 4 and 1 moved by one tile with the
    // neighbours' column (or the zero pad) shifted in; B^T along the row, then down the columns
    __global const float* xn = xq + (long)n * C * H * W;
    int ty[VT], tx[VT];
#pragma unroll
    for (int h = 0; h < VT; ++h) ty[h] = pos[h] / TW, tx[h] = pos[h] - ty[h] * TW;
    for (int ci = 0; ci < C; ++ci) {
      __global const float* xc = xn + (long)ci * H * W;
      if (ci + 1 < C) {  // the next channel's lines
#pragma unroll
        for (int h = 0; h < VT; ++h)
#pragma unroll
          for (int r = 0; r < 6; ++r) {
            const int sy = clamp(4 * ty[h] - 1 + r, 0, H - 1);
#pragma unroll
            for (int q = 0; q < 4; ++q)  // (RAW 2: rows sy and sy + 4, 32 columns each)
              __builtin_prefetch(xc + H * W + (RAW == 2 ? (long)min(sy + 4 * (q >> 1), H - 1) * W + 16 * (q & 1)
                                                        : (long)sy * W + 4 * tx[h] + 16 * q), 0, 3);
          }
      }
#pragma unroll
      for (int h = 0; h < VT; ++h) {
        float16 t[6][6];
#pragma unroll
        for (int r = 0; r < 6; ++r) {
          const int sy = 4 * ty[h] - 1 + r;
          float16 d[6];
#if RAW == 2
          // TW = 8: lanes 0-7 tile row ty, lanes 8-15 tile row ty + 1 (input rows 4 apart), each
          // half a whole image row of 32 columns split by column mod 4; the pads at both ends
          const int sb = sy + 4;
          const bool va = sy >= 0 && sy < H, vb = sb >= 0 && sb < H;
          __global const float* qa = xc + (long)clamp(sy, 0, H - 1) * W;
          __global const float* qb = xc + (long)clamp(sb, 0, H - 1) * W;
          const float16 a0 = vload16(0, qa), a1 = vload16(1, qa), b0 = vload16(0, qb), b1 = vload16(1, qb);
          const float16 ea = (float16)(a0.even, a1.even), oa = (float16)(a0.odd, a1.odd);
          const float16 eb = (float16)(b0.even, b1.even), ob = (float16)(b0.odd, b1.odd);
          const float16 zero = (float16)(0.f);
          const int16 keep = select((int16)(vb ? -1 : 0), (int16)(va ? -1 : 0), lane < 8);
          d[1] = select(zero, (float16)(ea.even, eb.even), keep);
          d[2] = select(zero, (float16)(oa.even, ob.even), keep);
          d[3] = select(zero, (float16)(ea.odd, eb.odd), keep);
          d[4] = select(zero, (float16)(oa.odd, ob.odd), keep);
          d[0] = __builtin_shufflevector(d[4], zero, 16, 0, 1, 2, 3, 4, 5, 6, 16, 8, 9, 10, 11, 12, 13, 14);
          d[5] = __builtin_shufflevector(d[1], zero, 1, 2, 3, 4, 5, 6, 7, 16, 9, 10, 11, 12, 13, 14, 15, 16);
#else
          if (sy < 0 || sy >= H) {
#pragma unroll
            for (int j = 0; j < 6; ++j) d[j] = (float16)(0.f);
          } else {
            __global const float* q = xc + (long)sy * W + 4 * tx[h];
            const float16 u0 = vload16(0, q), u1 = vload16(1, q), u2 = vload16(2, q), u3 = vload16(3, q);
            const float16 e01 = (float16)(u0.even, u1.even), e23 = (float16)(u2.even, u3.even);
            const float16 o01 = (float16)(u0.odd, u1.odd), o23 = (float16)(u2.odd, u3.odd);
            d[1] = (float16)(e01.even, e23.even);
            d[2] = (float16)(o01.even, o23.even);
            d[3] = (float16)(e01.odd, e23.odd);
            d[4] = (float16)(o01.odd, o23.odd);
            const float16 left = (float16)(tx[h] > 0 ? q[-1] : 0.f), right = (float16)(tx[h] + 16 < TW ? q[64] : 0.f);
            d[0] = __builtin_shufflevector(d[4], left, 16, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14);
            d[5] = __builtin_shufflevector(d[1], right, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16);
          }
#endif
          WINO4_BT(d[0], d[1], d[2], d[3], d[4], d[5], t[r][0], t[r][1], t[r][2], t[r][3], t[r][4], t[r][5])
        }
        __global float* vo = vs + (long)ci * TB + h * 16;
#pragma unroll
        for (int b = 0; b < 6; ++b) {
          float16 o[6];
          WINO4_BT(t[0][b], t[1][b], t[2][b], t[3][b], t[4][b], t[5][b], o[0], o[1], o[2], o[3], o[4], o[5])
#pragma unroll
          for (int a = 0; a < 6; ++a) vstore16(o[a], 0, vo + (long)(a * 6 + b) * C * TB);
        }
      }
    }
#else
    // 1. input transform: per column j of the patch B^T d[:, j], then per row t[i, :] B
    __global const float* xn = xq + (long)n * C * 16 * PQ;
    for (int ci = 0; ci < C; ++ci) {
      __global const float* xc = xn + (long)ci * 16 * PQ;
      if (ci + 1 < C) {  // the next channel's lines (as in cl/conv_wino_cpu.cl)
        __global const float* xf = xc + 16 * PQ;
#pragma unroll
        for (int h = 0; h < VT; ++h)
#pragma unroll
          for (int q = 0; q < 32; ++q) {
            __builtin_prefetch(xf + pos[h] + (q >> 1) * PQ + (q & 1) * TW, 0, 3);
            __builtin_prefetch(xf + pos[h] + (q >> 1) * PQ + (q & 1) * TW + 16, 0, 3);
          }
      }
#pragma unroll
      for (int h = 0; h < VT; ++h) {
        __global const float* p = xc + pos[h];
        float16 t[6][6];
#pragma unroll
        for (int j = 0; j < 6; ++j) {
          float16 d[6];
#pragma unroll
          for (int r = 0; r < 6; ++r) d[r] = vload16(0, p + ((r & 3) * 4 + (j & 3)) * PQ + (r >> 2) * TW + (j >> 2));
          if (j >= 4)  // the lanes at tx = TW - 1 (lane fx[h] + m TW, tile row fy[h] + m)
            for (int m = 0, l = fx[h]; l < fn[h]; ++m, l += TW) {
#pragma unroll
              for (int r = 0; r < 6; ++r)
                d[r] = select(d[r], (float16)(xc[((r & 3) * 4 + j - 4) * PQ + eoff + fy[h] + m + (r >> 2)]),
                              lane == l);
            }
          WINO4_BT(d[0], d[1], d[2], d[3], d[4], d[5], t[0][j], t[1][j], t[2][j], t[3][j], t[4][j], t[5][j])
        }
        __global float* vo = vs + (long)ci * TB + h * 16;
#pragma unroll
        for (int i = 0; i < 6; ++i) {
          float16 o[6];
          WINO4_BT(t[i][0], t[i][1], t[i][2], t[i][3], t[i][4], t[i][5], o[0], o[1], o[2], o[3], o[4], o[5])
#pragma unroll
          for (int j = 0; j < 6; ++j) vstore16(o[j], 0, vo + (long)(i * 6 + j) * C * TB);
        }
      }
    }
#endif
    // 2. per chunk of OBC out-channel blocks: per xi and block (RO x C) x (C x TB) into M, then
    // 3. the output transform of the chunk
    for (int obc = obs; obc < obe; obc += OBC) {
      const int obn = min(OBC, obe - obc);
      for (int xi = 0; xi < 36; ++xi) {
        for (int ob = obc; ob < obc + obn; ++ob)
          wino_block_gemm(C, vs + (long)xi * C * TB, up + ((long)xi * OBN + ob) * C * RO,
                          ms + ((long)xi * OBC + ob - obc) * RO * TB);
      }
      for (int ob = obc; ob < obc + obn; ++ob) {
        const int ocn = min(RO, OUTC - ob * RO);
        for (int r = 0; r < ocn; ++r) {
          __global float* yo = y + ((long)n * OUTC + ob * RO + r) * H * W;
          __global const float* mr = ms + (long)(ob - obc) * RO * TB + r * TB;
#pragma unroll
          for (int h = 0; h < VT; ++h) {
            float16 s[4][6];  // A^T m, column by column
#pragma unroll
            for (int j = 0; j < 6; ++j) {
              float16 m[6];
#pragma unroll
              for (int i = 0; i < 6; ++i) m[i] = vload16(h, mr + (long)(i * 6 + j) * OBC * RO * TB);
              WINO4_AT(m[0], m[1], m[2], m[3], m[4], m[5], s[0][j], s[1][j], s[2][j], s[3][j])
            }
            float16 q[4][4];
#pragma unroll
            for (int i = 0; i < 4; ++i) WINO4_AT(s[i][0], s[i][1], s[i][2], s[i][3], s[i][4], s[i][5], q[i][0], q[i][1],
                                                 q[i][2], q[i][3])
            const int f0 = fb * VT * 16 + h * 16;  // flattened index of lane 0's tile
            if (f0 >= T) continue;
            if (TW % 4 == 0 && f0 + 16 <= T) {
              // 4 tiles of one tile row per quarter vector: rows 4ty + i, columns 4(tx + l) + j
              // (interleave the four column vectors; per quarter 16 floats of one output row)
              __global float* yq[4];
#pragma unroll
              for (int g = 0; g < 4; ++g) {
                const int f = f0 + 4 * g, ty = f / TW;
                yq[g] = yo + 4 * ty * W + 4 * (f - ty * TW);
              }
#pragma unroll
              for (int i = 0; i < 4; ++i) {
                const float16 ab0 = SV_LO(q[i][0], q[i][1]), ab1 = SV_HI(q[i][0], q[i][1]);
                const float16 cd0 = SV_LO(q[i][2], q[i][3]), cd1 = SV_HI(q[i][2], q[i][3]);
                if (nt) {  // whole aligned lines (W a multiple of 16, y 64-byte aligned)
                  NT_STORE16(SV_P0(ab0, cd0), yq[0] + i * W);
                  NT_STORE16(SV_P1(ab0, cd0), yq[1] + i * W);
                  NT_STORE16(SV_P0(ab1, cd1), yq[2] + i * W);
                  NT_STORE16(SV_P1(ab1, cd1), yq[3] + i * W);
                } else {
                  vstore16(SV_P0(ab0, cd0), 0, yq[0] + i * W);
                  vstore16(SV_P1(ab0, cd0), 0, yq[1] + i * W);
                  vstore16(SV_P0(ab1, cd1), 0, yq[2] + i * W);
                  vstore16(SV_P1(ab1, cd1), 0, yq[3] + i * W);
                }
              }
            } else {
              float qs[4][4][16];
#pragma unroll
              for (int i = 0; i < 4; ++i)
#pragma unroll
                for (int j = 0; j < 4; ++j) vstore16(q[i][j], 0, qs[i][j]);
              for (int l = 0; l < 16 && f0 + l < T; ++l) {
                const int ty = (f0 + l) / TW, tx = f0 + l - ty * TW;
                __global float* yp = yo + (4 * ty) * W + 4 * tx;
                for (int i = 0; i < 4; ++i)
                  for (int j = 0; j < 4; ++j) yp[i * W + j] = qs[i][j][l];
              }
            }
          }
        }
      }
    }
  }
  if (nt) NT_FENCE();
}
