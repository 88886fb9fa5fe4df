// CPU-shaped direct 3x3 convolutions (NCHW, zero padding 1 or 0, cross-correlation), shaped like
// cl/gemm_cpu.cl: work-group size 1, no local memory, no barriers, register blocks of float16
// accumulators. Described here for stride 1; the -DS2 build (stride 2) reads a phase-split input
// instead, see TAP below.
//
// Layouts (Wp = W + 2; pad 0: x itself is the bordered plane):
//   padded input  xp[n][c][XS]: the plane (H+2) x Wp holds x with a zero border of 1, the rest
//                 of XS (>= (H+2)*Wp + 48) is zero, so every read of a kernel stays in bounds and
//                 finite without any test in the inner loops.
//   output positions are "flattened" p = oy*Wp + ox (0 <= ox < Wp): output p reads input
//                 xp[p + ky*Wp + kx]; positions with ox >= W are computed and discarded.
// Forward:       y  = conv3x3(xp = pad(x),  w)
// Backward data: gx = conv3x3(xp = pad(gy), w transposed (c <-> o) and flipped (t -> 8-t)), read in place
// Backward weight: gw[o][c][t] = sum_n sum_p gyp[n][o][p] * xp[n][c][p + ky*Wp + kx], where gyp is
//                 gy in the flattened layout (zeros at ox >= W and past H*Wp) with the RW out
//                 channels of a work-item interleaved per 16 positions (interleave_rows), accumulated in
//                 float16 lanes along p, reduced at the end; pixel chunks write partial sums
//                 that reduce_partials adds up (no atomics).
#ifndef RO
#define RO 8
#endif
#ifndef VN
#define VN 2
#endif
#define SEG (16 * VN)
// out channels per backward-weight work-item (host Shape::bw_rw): 3 for conv3x3_bwd_w (RW x 9
// float16 accumulators), 4 for conv3x3_bwd_w8
#ifndef RW
#define RW 3
#endif

// Where tap (ky, kx) of the output at flattened position p reads, relative to p, and which taps
// a build uses (host/conv_direct_cpu.cpp picks the build):
//   default: stride 1, xp bordered as above: ky*Wp + kx, Wp = W + 2.
//   -DS2:    stride 2, xp[n][c] holds the four phases xp_ab[i][j] = x[2i+a-pad][2j+b-pad] of the
//            plane, each (H+1) x Wp with Wp = W + 1, phase stride PQ = XS / 4: tap (ky, kx)
//            reads phase (ky & 1, kx & 1) shifted by (ky >> 1, kx >> 1).
// (As a row part and a column part: the stride-1 build then compiles to the plain row-pointer
// loop; one sum TAP = ROWOFF + COLOFF measured 25 % slower there.)
#if defined(S2)
#define WPAD 1
#define ROWOFF(ky) (((ky)&1) * 2 * PQ + ((ky) >> 1) * Wp)
#define COLOFF(kx) (((kx)&1) * PQ + ((kx) >> 1))
#else
#define WPAD 2
#define ROWOFF(ky) ((ky)*Wp)
#define COLOFF(kx) (kx)
#endif
#define TAP(ky, kx) (ROWOFF(ky) + COLOFF(kx))

// dst[plane][(y + oy) * dstride + x + ox] = src[plane][y][x]; every other element of the
// dst plane (plane stride PS) is zero. One work-item per plane.
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void repitch(int H, int W, int oy, int ox, int dstride, int PS, __global const float* src, long offSrc,
             __global float* dst) {
  const long plane = get_global_id(0);
  src += offSrc + plane * H * W;
  dst += plane * PS;
  int i = 0;
  const int first = oy * dstride;
  for (; i < first; ++i) dst[i] = 0.f;
  for (int yy = 0; yy < H; ++yy) {
    __global float* row = dst + (yy + oy) * dstride;
    __global const float* s = src + (long)yy * W;
    for (int xx = 0; xx < ox; ++xx) row[xx] = 0.f;
    int xx = 0;
    for (; xx + 16 <= W; xx += 16) vstore16(vload16(0, s + xx), 0, row + ox + xx);
    for (; xx < W; ++xx) row[ox + xx] = s[xx];
    for (xx = ox + W; xx < dstride; ++xx) row[xx] = 0.f;
  }
  for (i = (H + oy) * dstride; i < PS; ++i) dst[i] = 0.f;
}

// y[n][oc][oy][ox] = sum_ci sum_t wt(oc, ci, t) * xp[n][ci][p + ky*Wp + kx]. Work-item: RO out
// channels x SEG flattened positions. The weights are read in place, or packed:
//   flip == 0 (forward):       w is (OUTC, INC, 3, 3), wt(oc, ci, t) = w[(oc*INC + ci)*9 + t]
//   flip == 1 (backward data): w is (INC, OUTC, 3, 3), wt(oc, ci, t) = w[(ci*OUTC + oc)*9 + 8 - t]
//   flip == 2 (forward):       w is the forward weight packed by pack_w
// i.e. row pointer wr[r] (out channel, clamped to OUTC-1 past the end: computed, not stored),
// advanced by cs per in channel, tap t at +t or -t.
// rowmode: segments are laid along rows (nsegrow per row) so full segments store as vectors;
// otherwise segments tile the flattened plane (small images). G: out-channel blocks per group
// (see the work-item ids below).
#define CONV_CI_LOOP(TOFF)                                                          \
  for (int ci = 0; ci < INC; ++ci) {                                                \
    const long wo = (long)ci * cs;                                                  \
    _Pragma("unroll") for (int ky = 0; ky < 3; ++ky) {                              \
      __global const float* xr = xs + ROWOFF(ky);                                   \
      _Pragma("unroll") for (int kx = 0; kx < 3; ++kx) {                            \
        float16 xv[VN];                                                             \
        _Pragma("unroll") for (int v = 0; v < VN; ++v) xv[v] = vload16(0, xr + COLOFF(kx) + 16 * v); \
        _Pragma("unroll") for (int r = 0; r < RO; ++r) {                            \
          const float16 wv = (float16)(wr[r][wo + TOFF(ky * 3 + kx)]);              \
          _Pragma("unroll") for (int v = 0; v < VN; ++v) acc[r][v] = fma(wv, xv[v], acc[r][v]); \
        }                                                                           \
      }                                                                             \
    }                                                                               \
    xs += XS;                                                                       \
  }
#define TPLUS(t) (t)
// The RO weight-row pointers wr of out-channel block ob and their stride cs per in channel
// (flip as above; past OUTC the last row, computed and not stored).
#define WEIGHT_ROWS(wr, cs)                                                                  \
  const long cs = flip == 2 ? 9 * RO : flip ? (long)OUTC * 9 : 9;                           \
  __global const float* wr[RO];                                                             \
  _Pragma("unroll") for (int r = 0; r < RO; ++r) {                                          \
    const long oc = min(ob * RO + r, OUTC - 1);                                              \
    wr[r] = flip == 2 ? w + (long)ob * INC * 9 * RO + r : w + (flip ? oc * 9 : oc * INC * 9); \
  }
// acc (RO x VN vectors) to out channels ob*RO + r (< OUTC) of image yn at row oy, columns ox0 ...
#define STORE_SEGMENT(yn, oy, ox0)                                                  \
  _Pragma("unroll") for (int r = 0; r < RO; ++r) {                                  \
    const int oc = ob * RO + r;                                                     \
    if (oc < OUTC) {                                                                \
      __global float* yr = yn + ((long)oc * H + (oy)) * W + (ox0);                  \
      _Pragma("unroll") for (int v = 0; v < VN; ++v) vstore16(acc[r][v], v, yr);    \
    }                                                                               \
  }
#define TMINUS(t) (8 - (t))
#define TPACK(t) ((t)*RO)

// Forward weights packed per out-channel block for conv3x3 with flip == 2: wp[ob][ci][t][r] =
// w[ob*RO + r][ci][t] (0 past OUTC), so the RO weights of a tap are adjacent and one pointer
// reaches all of them. Work-item (ob, ci).
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void pack_w(int INC, int OUTC, __global const float* w, __global float* wp) {
  const int ob = get_global_id(0), ci = get_global_id(1);
  __global float* o = wp + ((long)ob * INC + ci) * 9 * RO;
#pragma unroll
  for (int t = 0; t < 9; ++t)
#pragma unroll
    for (int r = 0; r < RO; ++r) {
      const int oc = ob * RO + r;
      o[t * RO + r] = oc >= OUTC ? 0.f : w[((long)oc * INC + ci) * 9 + t];
    }
}

__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void conv3x3(int INC, int OUTC, int H, int W, int XS, int nsegrow, int rowmode, int G, int nseg, int spw,
             __global const float* xp, __global const float* w, int flip, __global float* y, long offY) {
  // ids (ob % G, n*nsw + sw, ob / G): the out-channel blocks of a group (whose weights fit in
  // cache) run over one input strip before the strip moves on, and each group streams the
  // input once. Each work-item runs spw consecutive segments (few in channels: too little work
  // per segment to carry a work-item's start-up cost).
  const int ob = get_global_id(2) * G + get_global_id(0);
  if (ob * RO >= OUTC) return;
  const int nsw = (nseg + spw - 1) / spw;
  const int sw = get_global_id(1) % nsw;
  const int n = get_global_id(1) / nsw;
  const int seg_end = min(nseg, (sw + 1) * spw);
  for (int seg = sw * spw; seg < seg_end; ++seg) {
  const int Wp = W + WPAD;
#ifdef S2
  const int PQ = XS / 4;  // phase stride (ROWOFF / COLOFF)
#endif
  const int p0 = rowmode ? (seg / nsegrow) * Wp + (seg % nsegrow) * SEG : seg * SEG;
  __global const float* xs = xp + (long)n * INC * XS + p0;
  WEIGHT_ROWS(wr, cs)

  float16 acc[RO][VN];
#pragma unroll
  for (int r = 0; r < RO; ++r)
#pragma unroll
    for (int v = 0; v < VN; ++v) acc[r][v] = (float16)(0.f);

  if (flip == 2) {
    CONV_CI_LOOP(TPACK)
  } else if (flip) {
    CONV_CI_LOOP(TMINUS)
  } else {
    CONV_CI_LOOP(TPLUS)
  }

  __global float* yn = y + offY + (long)n * OUTC * H * W;
  const int oy0 = p0 / Wp, ox0 = p0 - oy0 * Wp;
  if (ox0 + SEG <= W && oy0 < H) {
    STORE_SEGMENT(yn, oy0, ox0)
    continue;
  }
#pragma unroll
  for (int r = 0; r < RO; ++r) {
    const int oc = ob * RO + r;
    if (oc >= OUTC) break;
    float t[SEG];
#pragma unroll
    for (int v = 0; v < VN; ++v) vstore16(acc[r][v], v, t);
    int oy = oy0, ox = ox0;
    for (int j = 0; j < SEG; ++j) {
      if (oy < H && ox < W && (!rowmode || oy == oy0)) yn[((long)oc * H + oy) * W + ox] = t[j];
      if (++ox == Wp) {
        ox = 0;
        ++oy;
      }
    }
  }
  }  // segments
}

// conv3x3 without the bordered copy, for whole-vector rows (W a multiple of SEG): the same
// work-items, weights (flip) and accumulation as conv3x3, but the three input rows of a segment
// are read straight from x (planes SH x SW, plane stride SH*SW): row oy + ky - pad, columns
// ox0 + kx - pad. pad 0: x is (H+2) x (W+2), every read is inside its row. pad 1: x is H x W;
// a row above or below the image reads zrow (>= 64 zeros, not advanced per channel) and the
// first / last segment of a row shifts a zero into the lane left of column 0 / right of W-1.
// (Four separate macros: one LOADX_EDGES(L, R) with constant flags and the same branches
// compiled to slower code, c128 32^2 forward 232 vs 308 GFLOP/s.)
#define LOADX_IN(xr, kx, xv) \
  _Pragma("unroll") for (int v = 0; v < VN; ++v) xv[v] = vload16(0, xr + (kx) - pad + 16 * v);
// pad 1 only: kx = 0 of the first segment reads column -1 (zero) in lane 0 of vector 0
#define LOADX_L(xr, kx, xv)                                                                    \
  _Pragma("unroll") for (int v = 0; v < VN; ++v) {                                               \
    if ((kx) == 0 && v == 0) {                                                                 \
      const float16 t = vload16(0, xr);                                                        \
      xv[0] = (float16)(0.f, t.s0, t.s1, t.s2, t.s3, t.s4, t.s5, t.s6, t.s7, t.s8, t.s9, t.sa, t.sb, t.sc, t.sd, t.se); \
    } else {                                                                                   \
      xv[v] = vload16(0, xr + (kx) - 1 + 16 * v);                                              \
    }                                                                                          \
  }
// pad 1 only: kx = 2 of the last segment reads column W (zero) in lane 15 of the last vector
#define LOADX_R(xr, kx, xv)                                                                    \
  _Pragma("unroll") for (int v = 0; v < VN; ++v) {                                               \
    if ((kx) == 2 && v == VN - 1) {                                                            \
      const float16 t = vload16(0, xr + 16 * v);                                               \
      xv[v] = (float16)(t.s1, t.s2, t.s3, t.s4, t.s5, t.s6, t.s7, t.s8, t.s9, t.sa, t.sb, t.sc, t.sd, t.se, t.sf, 0.f); \
    } else {                                                                                   \
      xv[v] = vload16(0, xr + (kx) - 1 + 16 * v);                                              \
    }                                                                                          \
  }
// both (a row of one segment)
#define LOADX_LR(xr, kx, xv)                                                                   \
  _Pragma("unroll") for (int v = 0; v < VN; ++v) {                                               \
    if ((kx) == 0 && v == 0) {                                                                 \
      const float16 t = vload16(0, xr);                                                        \
      xv[0] = (float16)(0.f, t.s0, t.s1, t.s2, t.s3, t.s4, t.s5, t.s6, t.s7, t.s8, t.s9, t.sa, t.sb, t.sc, t.sd, t.se); \
    } else if ((kx) == 2 && v == VN - 1) {                                                     \
      const float16 t = vload16(0, xr + 16 * v);                                               \
      xv[v] = (float16)(t.s1, t.s2, t.s3, t.s4, t.s5, t.s6, t.s7, t.s8, t.s9, t.sa, t.sb, t.sc, t.sd, t.se, t.sf, 0.f); \
    } else {                                                                                   \
      xv[v] = vload16(0, xr + (kx) - 1 + 16 * v);                                              \
    }                                                                                          \
  }
#define ROWS_CI_LOOP(LOADX, TOFF)                                                   \
  for (int ci = 0; ci < INC; ++ci) {                                                \
    const long wo = (long)ci * cs;                                                  \
    _Pragma("unroll") for (int ky = 0; ky < 3; ++ky) {                              \
      __global const float* xr = rp[ky];                                            \
      _Pragma("unroll") for (int kx = 0; kx < 3; ++kx) {                            \
        float16 xv[VN];                                                             \
        LOADX(xr, kx, xv)                                                           \
        _Pragma("unroll") for (int r = 0; r < RO; ++r) {                            \
          const float16 wv = (float16)(wr[r][wo + TOFF(ky * 3 + kx)]);              \
          _Pragma("unroll") for (int v = 0; v < VN; ++v) acc[r][v] = fma(wv, xv[v], acc[r][v]); \
        }                                                                           \
      }                                                                             \
    }                                                                               \
    _Pragma("unroll") for (int ky = 0; ky < 3; ++ky) rp[ky] += rs[ky];              \
  }
#define ROWS_FLIPS(LOADX)              \
  if (flip == 2) {                     \
    ROWS_CI_LOOP(LOADX, TPACK)         \
  } else if (flip) {                   \
    ROWS_CI_LOOP(LOADX, TMINUS)        \
  } else {                             \
    ROWS_CI_LOOP(LOADX, TPLUS)         \
  }

__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void conv3x3_rows(int INC, int OUTC, int H, int W, int pad, int G, int nseg, int spw, __global const float* x,
                  __global const float* zrow, __global const float* w, int flip, __global float* y) {
  const int ob = get_global_id(2) * G + get_global_id(0);
  if (ob * RO >= OUTC) return;
  const int nsw = (nseg + spw - 1) / spw;
  const int sw = get_global_id(1) % nsw;
  const int n = get_global_id(1) / nsw;
  const int seg_end = min(nseg, (sw + 1) * spw);
  const int nsegrow = W / SEG, SW = W + 2 - 2 * pad, SH = H + 2 - 2 * pad;
  const long PS = (long)SH * SW;
  WEIGHT_ROWS(wr, cs)
  for (int seg = sw * spw; seg < seg_end; ++seg) {
    const int oy = seg / nsegrow, ox0 = (seg % nsegrow) * SEG;
    __global const float* rp[3];
    long rs[3];
#pragma unroll
    for (int ky = 0; ky < 3; ++ky) {
      const int sy = oy + ky - pad;
      const bool in = sy >= 0 && sy < SH;
      rp[ky] = in ? x + (long)n * INC * PS + (long)sy * SW + ox0 : zrow + 16;
      rs[ky] = in ? PS : 0;
    }
    float16 acc[RO][VN];
#pragma unroll
    for (int r = 0; r < RO; ++r)
#pragma unroll
      for (int v = 0; v < VN; ++v) acc[r][v] = (float16)(0.f);
    const bool left = pad && ox0 == 0, right = pad && ox0 + SEG == W;
    if (left && right) {
      ROWS_FLIPS(LOADX_LR)
    } else if (left) {
      ROWS_FLIPS(LOADX_L)
    } else if (right) {
      ROWS_FLIPS(LOADX_R)
    } else {
      ROWS_FLIPS(LOADX_IN)
    }
    __global float* yn = y + (long)n * OUTC * H * W;
    STORE_SEGMENT(yn, oy, ox0)
  }
}

// Lane i of the result = sum of the lanes of v[i], i < 16.
inline float16 hsum16(float16* v) {
  float16 a[8], b[4], c[2];
#pragma unroll
  for (int i = 0; i < 8; ++i)
    a[i] = (float16)(v[2 * i].lo, v[2 * i + 1].lo) + (float16)(v[2 * i].hi, v[2 * i + 1].hi);
#pragma unroll
  for (int i = 0; i < 4; ++i) {
    const float16 u = a[2 * i], w = a[2 * i + 1];
    b[i] = (float16)(u.s0123, u.s89ab, w.s0123, w.s89ab) + (float16)(u.s4567, u.scdef, w.s4567, w.scdef);
  }
#pragma unroll
  for (int i = 0; i < 2; ++i) {
    const float16 u = b[2 * i], w = b[2 * i + 1];
    c[i] = (float16)(u.s01, u.s45, u.s89, u.scd, w.s01, w.s45, w.s89, w.scd) +
           (float16)(u.s23, u.s67, u.sab, u.sef, w.s23, w.s67, w.sab, w.sef);
  }
  return (float16)(c[0].even, c[1].even) + (float16)(c[0].odd, c[1].odd);
}

// gy in the flattened layout of the backward weight, the RW out channels of a block interleaved
// per 16 positions: gyi[n][ob][p/16][r][p%16] = gy[n][ob*RW + r][oy][ox] for p = oy*Wp + ox,
// zero at ox >= W, past H*Wp (up to Lp, a multiple of 16) and past O. One stream per block
// instead of RW row streams: 1.0-1.2x on most SEMM layers (c128 32^2: 141 -> 166 GFLOP/s,
// c512 4^2 batch 4: 148 -> 180), 0.9x at c32 256^2 batch 1, where the copy costs more than it saves.
// Work-item n*OB + ob.
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void interleave_rows(int O, int OB, int H, int W, int Wp, int Lp, __global const float* gy, __global float* gyi) {
  const int item = get_global_id(0), n = item / OB, ob = item - n * OB;
  gyi += (long)item * RW * Lp;
  __global const float* src[RW];
  bool valid[RW];
#pragma unroll
  for (int r = 0; r < RW; ++r) {
    valid[r] = ob * RW + r < O;
    src[r] = gy + ((long)n * O + min(ob * RW + r, O - 1)) * H * W;
  }
  for (int qb = 0; qb < Lp / 16; ++qb) {
    const int p0 = qb * 16, oy = p0 / Wp, ox = p0 - oy * Wp;
    __global float* dst = gyi + qb * 16 * RW;
    if (oy < H && ox + 16 <= W) {  // the block lies inside one row: vectors
#pragma unroll
      for (int r = 0; r < RW; ++r) vstore16(valid[r] ? vload16(0, src[r] + (long)oy * W + ox) : (float16)(0.f), r, dst);
      continue;
    }
    for (int j = 0; j < 16; ++j) {
      const int p = p0 + j, y = p / Wp, x = p - y * Wp;
      const bool in = y < H && x < W;
#pragma unroll
      for (int r = 0; r < RW; ++r) dst[r * 16 + j] = in && valid[r] ? src[r][(long)y * W + x] : 0.f;
    }
  }
}

// The work-item's share of a weight-gradient chunk (both kernels below): out-channel block obk
// (o0 ...), in channels [cb*cc, c1), images [n0, n1), flattened pixels [q0, q1); part advanced to
// the chunk. PQ: the phase stride of the stride-2 build (TAP reads it).
#ifdef S2
#define BWD_W_PQ const int PQ = XS / 4;
#else
#define BWD_W_PQ
#endif
#define BWD_W_ITEM                                                                      \
  const int obk = get_global_id(0), cb = get_global_id(1), chunk = get_global_id(2);    \
  const int ng = chunk / pchunks, pc = chunk - ng * pchunks;                            \
  const int n0 = ng * ipc, n1 = min(N, n0 + ipc);                                       \
  const int q0 = pc * pch, q1 = min(Lp, q0 + pch);                                      \
  const int Wp = W + WPAD;                                                              \
  BWD_W_PQ                                                                              \
  const int o0 = obk * RW, OB = (O + RW - 1) / RW;                                      \
  part += (long)chunk * O * C * 9;                                                      \
  const int c1 = min(C, (cb + 1) * cc);

// Partial weight gradient of one chunk (images [ng*ipc, ...), flattened pixels [pc*pch, ...)):
// part[chunk][o][c][t] for RW out channels x cc in channels per work-item (written for RW == 3).
#if RW == 3
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void conv3x3_bwd_w(int N, int C, int O, int W, int XS, int Lp, int ipc, int pch, int pchunks, int cc,
                   __global const float* xp, __global const float* gyp, __global float* part) {
  BWD_W_ITEM
  for (int c = cb * cc; c < c1; ++c) {
    float16 acc[RW][9];
#pragma unroll
    for (int r = 0; r < RW; ++r)
#pragma unroll
      for (int t = 0; t < 9; ++t) acc[r][t] = (float16)(0.f);
    for (int n = n0; n < n1; ++n) {
      __global const float* xs = xp + ((long)n * C + c) * XS;
      __global const float* gi = gyp + ((long)n * OB + obk) * RW * Lp;  // interleave_rows
      for (int q = q0; q < q1; q += 16) {
        const float16 gv0 = vload16(0, gi + q * RW), gv1 = vload16(1, gi + q * RW), gv2 = vload16(2, gi + q * RW);
#pragma unroll
        for (int ky = 0; ky < 3; ++ky)
#pragma unroll
          for (int kx = 0; kx < 3; ++kx) {
            const float16 xv = vload16(0, xs + q + TAP(ky, kx));
            acc[0][ky * 3 + kx] = fma(gv0, xv, acc[0][ky * 3 + kx]);
            acc[1][ky * 3 + kx] = fma(gv1, xv, acc[1][ky * 3 + kx]);
            acc[2][ky * 3 + kx] = fma(gv2, xv, acc[2][ky * 3 + kx]);
          }
      }
    }
    // Horizontal sums of the 27 accumulators by a transpose-and-add tree (16 at a time).
    float16 v[32];
#pragma unroll
    for (int r = 0; r < RW; ++r)
#pragma unroll
      for (int t = 0; t < 9; ++t) v[r * 9 + t] = acc[r][t];
#pragma unroll
    for (int i = RW * 9; i < 32; ++i) v[i] = (float16)(0.f);
    float sums[32];
#pragma unroll
    for (int g = 0; g < 2; ++g) vstore16(hsum16(v + 16 * g), g, sums);
#pragma unroll
    for (int r = 0; r < RW; ++r) {
      if (o0 + r >= O) break;
#pragma unroll
      for (int t = 0; t < 9; ++t) part[((long)(o0 + r) * C + c) * 9 + t] = sums[r * 9 + t];
    }
  }
}

#endif

// conv3x3_bwd_w for 8-float devices (16 ymm registers, where its 27 float16 accumulators would
// spill): the same work-items, chunks and result, with the taps of one kernel row ky at a time in
// RW x 3 float8 accumulators (RW = 4: 12 registers, plus the 3 x vectors and one gy vector), the
// rows one after another over the same pixel chunk (gy is then read three times, from cache).
// 4 out channels against 3 (9 accumulators, 3 gy vectors live; 7 loads per 12 FMAs instead of 6
// per 9), in-run alternation, 3 runs (2-core Zen 3): c32 256^2 1.03-1.08, c64 128^2 1.05-1.08,
// c128 64^2 and 32^2 1.03-1.16, stride 2 from 257^2 and 129^2 1.05-1.12, 256 channels and up
// 1.00-1.05.
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void conv3x3_bwd_w8(int N, int C, int O, int W, int XS, int Lp, int ipc, int pch, int pchunks, int cc,
                    __global const float* xp, __global const float* gyp, __global float* part) {
  BWD_W_ITEM
  for (int c = cb * cc; c < c1; ++c) {
    float sums[RW][9];
    for (int ky = 0; ky < 3; ++ky) {
      float8 acc[RW][3];
#pragma unroll
      for (int r = 0; r < RW; ++r)
#pragma unroll
        for (int kx = 0; kx < 3; ++kx) acc[r][kx] = (float8)(0.f);
      for (int n = n0; n < n1; ++n) {
        __global const float* xs = xp + ((long)n * C + c) * XS + ROWOFF(ky);
        __global const float* gi = gyp + ((long)n * OB + obk) * RW * Lp;  // interleave_rows
        for (int q = q0; q < q1; q += 16) {
#pragma unroll
          for (int h = 0; h < 2; ++h) {
            float8 xv[3];
#pragma unroll
            for (int kx = 0; kx < 3; ++kx) xv[kx] = vload8(0, xs + q + 8 * h + COLOFF(kx));
#pragma unroll
            for (int r = 0; r < RW; ++r) {
              const float8 g = vload8(0, gi + q * RW + r * 16 + 8 * h);
#pragma unroll
              for (int kx = 0; kx < 3; ++kx) acc[r][kx] = fma(g, xv[kx], acc[r][kx]);
            }
          }
        }
      }
#pragma unroll
      for (int r = 0; r < RW; ++r)
#pragma unroll
        for (int kx = 0; kx < 3; ++kx) {
          const float4 a = acc[r][kx].lo + acc[r][kx].hi;
          const float2 b = a.lo + a.hi;
          sums[r][ky * 3 + kx] = b.x + b.y;
        }
    }
#pragma unroll
    for (int r = 0; r < RW; ++r) {
      if (o0 + r >= O) break;
#pragma unroll
      for (int t = 0; t < 9; ++t) part[((long)(o0 + r) * C + c) * 9 + t] = sums[r][t];
    }
  }
}

// out[i] = sum_j part[j][i], j < nparts, i < len (16 outputs per work-item).
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void reduce_partials(int len, int nparts, __global const float* part, __global float* out, long offOut) {
  const int i0 = get_global_id(0) * 16;
  out += offOut;
  if (i0 + 16 <= len) {
    float16 s = vload16(0, part + i0);
    for (int j = 1; j < nparts; ++j) s += vload16(0, part + (long)j * len + i0);
    vstore16(s, 0, out + i0);
  } else {
    for (int i = i0; i < len; ++i) {
      float s = 0.f;
      for (int j = 0; j < nparts; ++j) s += part[(long)j * len + i];
      out[i] = s;
    }
  }
}

// Small planes, backward weight as one GEMM over all images (see host/conv_direct_cpu.cpp), for an
// output of P pixels, OW wide: colT[n*P + p][c*9 + t] = x[n][c][S y + ky - PAD][S x + kx - PAD] (0
// outside), p = y*OW + x. One work-item per (p, n).
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void im2col_t(int C, int H, int W, int OW, int S, int PAD, __global const float* x, __global float* colT) {
  const int p = get_global_id(0), n = get_global_id(1), P = get_global_size(0);
  const int yy = p / OW, xx = p - yy * OW;
  __global float* out = colT + ((long)n * P + p) * C * 9;
  x += (long)n * C * H * W;
  for (int c = 0; c < C; ++c) {
    __global const float* xc = x + (long)c * H * W;
#pragma unroll
    for (int ky = 0; ky < 3; ++ky)
#pragma unroll
      for (int kx = 0; kx < 3; ++kx) {
        const int sy = S * yy + ky - PAD, sx = S * xx + kx - PAD;
        out[c * 9 + ky * 3 + kx] = (sy >= 0 && sy < H && sx >= 0 && sx < W) ? xc[sy * W + sx] : 0.f;
      }
  }
}

// Stride 2: dst[plane] = the four phases of src[plane] (H x W), phase (a, b) at dst + (2a+b)*PQ,
// dst_ab[i][j] = src[2i+a-pad][2j+b-pad] (0 outside) for i < PH, j < Wq; the rest of each phase
// is zero. One work-item per (plane, row phase a): both column phases from one read of each row
// (32 floats split into their even and odd lanes).
// One column pair j of phase rows r0 / r1 from source row s, every bound checked.
#define PHASE_PAIR(j)                          \
  {                                            \
    const int x0 = 2 * (j) - pad, x1 = x0 + 1; \
    r0[j] = x0 >= 0 && x0 < W ? s[x0] : 0.f;   \
    r1[j] = x1 >= 0 && x1 < W ? s[x1] : 0.f;   \
  }
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void phase_split(int H, int W, int pad, int PH, int Wq, int PQ, __global const float* src, __global float* dst) {
  const long plane = get_global_id(0);
  const int a = get_global_id(1);
  src += plane * H * W;
  __global float* d0 = dst + (plane * 4 + 2 * a) * PQ;  // phase (a, 0)
  __global float* d1 = d0 + PQ;                         // phase (a, 1)
  for (int i = 0; i < PH; ++i) {
    const int sy = 2 * i + a - pad;
    __global float* r0 = d0 + i * Wq;
    __global float* r1 = d1 + i * Wq;
    if (sy < 0 || sy >= H) {
      for (int j = 0; j < Wq; ++j) r0[j] = 0.f, r1[j] = 0.f;
      continue;
    }
    __global const float* s = src + (long)sy * W;
    int j = 0;
    for (; j < (pad + 1) / 2; ++j) PHASE_PAIR(j)  // columns left of the image (pad 1: -1; pad 2: -2, -1)
    // whole blocks: 16 outputs per phase from src[2j - pad .. 2j - pad + 31]
    for (; j + 16 <= Wq && 2 * j - pad + 32 <= W; j += 16) {
      const float16 u = vload16(0, s + 2 * j - pad), v = vload16(0, s + 2 * j - pad + 16);
      vstore16((float16)(u.even, v.even), 0, r0 + j);
      vstore16((float16)(u.odd, v.odd), 0, r1 + j);
    }
    for (; j < Wq; ++j) PHASE_PAIR(j)
  }
  for (int i = PH * Wq; i < PQ; ++i) d0[i] = 0.f, d1[i] = 0.f;
}
