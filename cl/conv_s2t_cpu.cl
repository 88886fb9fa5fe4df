// CPU-shaped input gradient of a stride-2, pad-0 3x3 convolution (the transposed convolution;
// G's upsampling layers run the same pass), pixels in the lanes, work-group size 1, no local
// memory, no barriers.
//
// gx[n][c][iy][ix] = sum over o and the taps with iy = 2 oy + ky, ix = 2 ox + kx of
// w[o][c][ky][kx] gy[n][o][oy][ox]. By the parities of (iy, ix) that is four stride-1
// convolutions of gy with sub-kernels of 2x2, 2x1, 1x2 and 1x1 taps: with iy = 2i + a, ix = 2j + b,
//   (0, 0): w00 gy[i][j] + w02 gy[i][j-1] + w20 gy[i-1][j] + w22 gy[i-1][j-1]
//   (0, 1): w01 gy[i][j] + w21 gy[i-1][j]
//   (1, 0): w10 gy[i][j] + w12 gy[i][j-1]
//   (1, 1): w11 gy[i][j]
// A work-item takes one row iy in segments of PV consecutive j: per in channel o it loads the
// (up to) four gy vectors once, accumulates both column phases for RO out channels (2 x RO
// vectors), and interleaves the two phases into 2 PV consecutive pixels of gx when it stores.
// Each weight broadcast feeds one FMA of PV lanes (no wasted lanes, no masked taps).
//   gyb: gy zero-bordered by 1 (host conv3x3_bordered_copy: rows of SW = OW + 2 floats, plane stride XS, slack
//        after the last row): the border stands for i or j = -1 and OH or OW; vectors read past
//        a row only feed lanes that are not stored (rows padded to 16 floats, so that the loads
//        at j0 - 1 are aligned, ran 0.93-1.00x as fast: more bytes);
//   wp:  pack_w_s2t: wp[cb][o][t][r] = w[o][cb RO + r][t] (0 past C), the RO weights of a tap adjacent;
//   gx:  (N, C, IH, IW), IH = 2 OH + 1 or 2 OH + 2 (the last row then has no taps), IW likewise.
#ifndef PV
#define PV 8
#endif
#ifndef RO
#define RO 6
#endif
#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define VT CAT(float, PV)
#define VLOAD CAT(vload, PV)
#define VSTORE CAT(vstore, PV)
#if PV == 8
#define ILO(e, o) __builtin_shufflevector(e, o, 0, 8, 1, 9, 2, 10, 3, 11)
#define IHI(e, o) __builtin_shufflevector(e, o, 4, 12, 5, 13, 6, 14, 7, 15)
#else
#define ILO(e, o) __builtin_shufflevector(e, o, 0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23)
#define IHI(e, o) __builtin_shufflevector(e, o, 8, 24, 9, 25, 10, 26, 11, 27, 12, 28, 13, 29, 14, 30, 15, 31)
#endif

// Work-item (cb, o).
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void pack_w_s2t(int C, int O, __global const float* w, __global float* wp) {
  const int cb = get_global_id(0), o = get_global_id(1);
  __global float* q = wp + ((long)cb * O + o) * 9 * RO;
  for (int t = 0; t < 9; ++t)
    for (int r = 0; r < RO; ++r) {
      const int c = cb * RO + r;
      q[t * RO + r] = c < C ? w[((long)o * C + c) * 9 + t] : 0.f;
    }
}

// One gy row q (q[1 ..] = gy[.][j0 ..], q[0 ..] = gy[.][j0 - 1 ..]) into both column phases of the
// RO out channels: ae += w[te] gy[j] + w[tm] gy[j - 1], ao += w[to] gy[j]
#define TAP_FMA(acc, tap, v) \
  _Pragma("unroll") for (int r = 0; r < RO; ++r) acc[r] = fma((VT)(wq[(tap)*RO + r]), v, acc[r]);
#define ROW_TAPS(q, te, to, tm)     \
  {                                 \
    const VT a = VLOAD(0, (q) + 1); \
    TAP_FMA(ae, te, a)              \
    TAP_FMA(ao, to, a)              \
    const VT am = VLOAD(0, q);      \
    TAP_FMA(ae, tm, am)             \
  }

// Work-item (cb, row iy, n): the segments of a row; cb first so that the work-items that read
// the same gy rows run one after the other.
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void conv3x3t_s2_px(int C, int O, int IH, int IW, int XS, __global const float* gyb, __global const float* wp,
                    __global float* gx) {
  const int spr = (IW + 2 * PV - 1) / (2 * PV);
  const int cb = get_global_id(0), iy = get_global_id(1), n = get_global_id(2);
  // gy row i = iy / 2 (bordered row i + 1); p = row + j0 below, p - SW the same in row i - 1
  __global const float* row = gyb + (long)n * O * XS + ((iy >> 1) + 1) * SW;
  __global const float* wb = wp + (long)cb * O * 9 * RO;
  for (int s = 0; s < spr; ++s) {
    const int j0 = s * PV;
    VT ae[RO], ao[RO];
#pragma unroll
    for (int r = 0; r < RO; ++r) ae[r] = ao[r] = (VT)(0.f);
    __global const float* p = row + j0;
    __global const float* wq = wb;
    if (iy & 1) {  // ky = 1: taps 3 (even columns), 4 (odd), 5 (even, j - 1) on row i
      for (int o = 0; o < O; ++o, p += XS, wq += 9 * RO) ROW_TAPS(p, 3, 4, 5)
    } else {  // ky = 0 on row i, ky = 2 on row i - 1
      for (int o = 0; o < O; ++o, p += XS, wq += 9 * RO) {
        ROW_TAPS(p, 0, 1, 2)
        ROW_TAPS(p - SW, 6, 7, 8)
      }
    }
    // 2 PV pixels from ix = 2 j0 per out channel, the row's last segment masked
    const int ix0 = 2 * j0, rn = min(2 * PV, IW - ix0);
    __global float* gn = gx + ((long)n * C * IH + iy) * IW + ix0;
#pragma unroll
    for (int r = 0; r < RO; ++r) {
      const int c = cb * RO + r;
      if (c >= C) break;
      __global float* go = gn + (long)c * IH * IW;
      const VT lo = ILO(ae[r], ao[r]), hi = IHI(ae[r], ao[r]);
      if (rn == 2 * PV) {
        VSTORE(lo, 0, go);
        VSTORE(hi, 0, go + PV);
      } else {
        float t[2 * PV];
        VSTORE(lo, 0, t);
        VSTORE(hi, 0, t + PV);
        for (int k = 0; k < rn; ++k) go[k] = t[k];
      }
    }
  }
}
