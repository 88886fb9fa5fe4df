// Resampling and layout kernels, all in gather form (no atomics): upfirdn2d, reflection pad and
// its adjoint, bilinear x2 and its adjoint, block copy (concat / narrow), flip along W.
// Each work-item writes `chunk` consecutive outputs of a (planes, OH, OW) output.

__kernel void upfirdn2d(long total, int chunk, __global const float* x, int H, int W, __global const float* k,
                        int kh, int kw, int corr, int up, int down, int px0, int py0, int OH, int OW,
                        __global float* y) {
  long i0 = (long)get_global_id(0) * chunk;
  long i1 = min(i0 + chunk, total);
  for (long i = i0; i < i1; ++i) {
    int ox = (int)(i % OW);
    long t = i / OW;
    int oy = (int)(t % OH);
    long plane = t / OH;
    __global const float* xp = x + plane * H * W;
    float acc = 0.f;
    for (int ky = 0; ky < kh; ++ky) {
      int uy = oy * down + ky - py0;  // index in the zero-inserted signal
      if (uy < 0 || uy >= H * up || uy % up) continue;
      int iy = uy / up;
      int wy = corr ? ky : kh - 1 - ky;
      for (int kx = 0; kx < kw; ++kx) {
        int ux = ox * down + kx - px0;
        if (ux < 0 || ux >= W * up || ux % up) continue;
        int wx = corr ? kx : kw - 1 - kx;
        acc += xp[iy * W + ux / up] * k[wy * kw + wx];
      }
    }
    y[i] = acc;
  }
}

inline int reflect(int i, int n) { return i < 0 ? -i : (i >= n ? 2 * n - 2 - i : i); }

__kernel void pad_reflect(long total, int chunk, __global const float* x, int H, int W, int left, int top, int OH,
                          int OW, __global float* y) {
  long i0 = (long)get_global_id(0) * chunk;
  long i1 = min(i0 + chunk, total);
  for (long i = i0; i < i1; ++i) {
    int ox = (int)(i % OW);
    long t = i / OW;
    int oy = (int)(t % OH);
    long plane = t / OH;
    y[i] = x[plane * H * W + reflect(oy - top, H) * W + reflect(ox - left, W)];
  }
}

// Sum of the padded positions that read input pixel i: i itself, its mirror above and below.
inline int mirrors(int i, int n, int before, int out, int* c) {
  int m = 0;
  int cand[3] = {i, -i, 2 * n - 2 - i};
  for (int j = 0; j < 3; ++j) {
    if (j == 1 && i == 0) continue;
    if (j == 2 && i == n - 1) continue;
    int o = cand[j] + before;
    if (o >= 0 && o < out && reflect(cand[j], n) == i) c[m++] = o;
  }
  return m;
}

__kernel void pad_reflect_adjoint(long total, int chunk, __global const float* g, int H, int W, int left, int top,
                                  int OH, int OW, __global float* gx) {
  long i0 = (long)get_global_id(0) * chunk;
  long i1 = min(i0 + chunk, total);
  for (long i = i0; i < i1; ++i) {
    int ix = (int)(i % W);
    long t = i / W;
    int iy = (int)(t % H);
    long plane = t / H;
    int cy[3], cx[3];
    int ny = mirrors(iy, H, top, OH, cy), nx = mirrors(ix, W, left, OW, cx);
    float acc = 0.f;
    for (int a = 0; a < ny; ++a)
      for (int b = 0; b < nx; ++b) acc += g[plane * OH * OW + cy[a] * OW + cx[b]];
    gx[i] = acc;
  }
}

// CPU-shaped rows forms of pad_reflect and its adjoint: a row copy between the mirrored columns
// (contiguous, vectorisable); the adjoint gathers, for each input row, the padded rows that read
// it (itself and its mirrors among the pad rows) and folds their mirrored columns back.
__kernel __attribute__((reqd_work_group_size(1, 1, 1))) void pad_reflect_rows(long rows, int chunk,
                                                                              __global const float* x, int H, int W,
                                                                              int left, int top, int OH, int OW,
                                                                              __global float* y) {
  long r0 = (long)get_global_id(0) * chunk;
  long r1 = min(r0 + chunk, rows);
  for (long r = r0; r < r1; ++r) {
    long plane = r / OH;
    int oy = (int)(r % OH);
    __global const float* xr = x + (plane * H + reflect(oy - top, H)) * W;
    __global float* yr = y + r * OW;
    for (int ox = 0; ox < left; ++ox) yr[ox] = xr[reflect(ox - left, W)];
    __global float* yc = yr + left;
    for (int ix = 0; ix < W; ++ix) yc[ix] = xr[ix];
    for (int ox = left + W; ox < OW; ++ox) yr[ox] = xr[reflect(ox - left, W)];
  }
}

__kernel __attribute__((reqd_work_group_size(1, 1, 1))) void pad_reflect_adjoint_rows(long rows, int chunk,
                                                                                      __global const float* g, int H,
                                                                                      int W, int left, int top, int OH,
                                                                                      int OW, __global float* gx) {
  long r0 = (long)get_global_id(0) * chunk;
  long r1 = min(r0 + chunk, rows);
  for (long r = r0; r < r1; ++r) {
    long plane = r / H;
    int iy = (int)(r % H);
    __global float* o = gx + r * W;
    for (int ix = 0; ix < W; ++ix) o[ix] = 0.f;
    // padded rows reading input row iy: iy + top, and pad rows (above: [0, top), below: [top + H, OH))
    for (int k = -1; k < OH - H; ++k) {
      int oy = k < 0 ? iy + top : (k < top ? k : H + k);
      if (k >= 0 && reflect(oy - top, H) != iy) continue;
      __global const float* gr = g + (plane * OH + oy) * OW;
      __global const float* gc = gr + left;
      for (int ix = 0; ix < W; ++ix) o[ix] += gc[ix];
      for (int ox = 0; ox < left; ++ox) o[reflect(ox - left, W)] += gr[ox];
      for (int ox = left + W; ox < OW; ++ox) o[reflect(ox - left, W)] += gr[ox];
    }
  }
}

// Bilinear x2, align_corners=False: source coordinate max((o + 0.5) / 2 - 0.5, 0).
inline void taps(int o, int n, int* i0, int* i1, float* l) {
  float src = fmax(((float)o + 0.5f) * 0.5f - 0.5f, 0.f);
  int a = (int)floor(src);
  *i0 = a;
  *i1 = min(a + 1, n - 1);
  *l = src - (float)a;
}

__kernel void bilinear2x(long total, int chunk, __global const float* x, int H, int W, __global float* y) {
  long i0 = (long)get_global_id(0) * chunk;
  long i1 = min(i0 + chunk, total);
  const int OH = 2 * H, OW = 2 * W;
  for (long i = i0; i < i1; ++i) {
    int ox = (int)(i % OW);
    long t = i / OW;
    int oy = (int)(t % OH);
    long plane = t / OH;
    int y0, y1, x0, x1;
    float ly, lx;
    taps(oy, H, &y0, &y1, &ly);
    taps(ox, W, &x0, &x1, &lx);
    __global const float* p = x + plane * H * W;
    float top = (1.f - lx) * p[y0 * W + x0] + lx * p[y0 * W + x1];
    float bot = (1.f - lx) * p[y1 * W + x0] + lx * p[y1 * W + x1];
    y[i] = (1.f - ly) * top + ly * bot;
  }
}

inline float tap_weight(int o, int n, int i) {
  int a, b;
  float l;
  taps(o, n, &a, &b, &l);
  return (a == i ? 1.f - l : 0.f) + (b == i ? l : 0.f);
}

__kernel void bilinear2x_adjoint(long total, int chunk, __global const float* g, int H, int W, __global float* gx) {
  long i0 = (long)get_global_id(0) * chunk;
  long i1 = min(i0 + chunk, total);
  const int OH = 2 * H, OW = 2 * W;
  for (long i = i0; i < i1; ++i) {
    int ix = (int)(i % W);
    long t = i / W;
    int iy = (int)(t % H);
    long plane = t / H;
    float acc = 0.f;
    for (int oy = max(2 * iy - 2, 0); oy <= min(2 * iy + 2, OH - 1); ++oy) {
      float wy = tap_weight(oy, H, iy);
      if (wy == 0.f) continue;
      for (int ox = max(2 * ix - 2, 0); ox <= min(2 * ix + 2, OW - 1); ++ox) {
        float wx = tap_weight(ox, W, ix);
        if (wx != 0.f) acc += wy * wx * g[plane * OH * OW + oy * OW + ox];
      }
    }
    gx[i] = acc;
  }
}

__kernel void flip_w(long total, int chunk, __global const float* x, int W, __global float* y) {
  long i0 = (long)get_global_id(0) * chunk;
  long i1 = min(i0 + chunk, total);
  for (long i = i0; i < i1; ++i) {
    long row = i / W;
    int c = (int)(i % W);
    y[i] = x[row * W + (W - 1 - c)];
  }
}

// out[b, a, r] = x[a, b, r] for x viewed as (A, B, R): swaps the first two axes.
__kernel void transpose01(long total, int chunk, __global const float* x, int A, int B, int R, __global float* y) {
  long i0 = (long)get_global_id(0) * chunk;
  long i1 = min(i0 + chunk, total);
  for (long i = i0; i < i1; ++i) {
    int r = (int)(i % R);
    long t = i / R;
    int a = (int)(t % A), b = (int)(t / A);
    y[i] = x[((long)a * B + b) * R + r];
  }
}

// ---- CPU-shaped row kernels: one work-item owns whole output rows. ----

// fir_rows exists only in the builds the host makes with -DFIR_KH/KW/UP/DOWN (taps and factors
// as constants: unrolled loops, no branches on them).
#ifdef FIR_KH

// One upfirdn2d output (oy, ox) of a plane, every bound checked: the row ends.
inline float fir_point(__global const float* xp, int H, int W, __global const float* kk, int px0, int py0, int oy,
                       int ox) {
  float s = 0.f;
#pragma unroll
  for (int ky = 0; ky < FIR_KH; ++ky) {
    int t = oy * FIR_DOWN + ky - py0;
    if (t < 0 || (t & (FIR_UP - 1))) continue;  // up 2: odd rows of the zero-inserted input
    int iy = FIR_UP == 2 ? t >> 1 : t;
    if (iy >= H) continue;
#pragma unroll
    for (int kx = 0; kx < FIR_KW; ++kx) {
      int u = ox * FIR_DOWN + kx - px0;
      if (u < 0 || (u & (FIR_UP - 1))) continue;
      int ix = FIR_UP == 2 ? u >> 1 : u;
      if (ix < W) s += kk[ky * FIR_KW + kx] * xp[iy * W + ix];
    }
  }
  return s;
}

// For each tap (ky, kx) whose input row exists: w = its weight, xr = the input row, u = the
// input column of the block's first output; BODY accumulates.
#define FIR_TAPS(BODY)                                                 \
  _Pragma("unroll") for (int ky = 0; ky < FIR_KH; ++ky) {              \
    int t = oy * FIR_DOWN + ky - py0;                                  \
    if (t < 0 || (t & (FIR_UP - 1))) continue;                         \
    int iy = FIR_UP == 2 ? t >> 1 : t;                                 \
    if (iy >= H) continue;                                             \
    __global const float* xr = xp + iy * W;                            \
    _Pragma("unroll") for (int kx = 0; kx < FIR_KW; ++kx) {            \
      const float w = kk[ky * FIR_KW + kx];                            \
      const int u = ox * FIR_DOWN + kx - px0;                          \
      BODY                                                             \
    }                                                                  \
  }

// Four consecutive outputs from ox, every read inside the row (the caller checks): the same
// tap order as the 16-wide blocks, for the stretch between them and the row end.
inline float4 fir_block4(__global const float* xp, int H, int W, __global const float* kk, int px0, int py0, int oy,
                         int ox) {
  float4 acc = (float4)(0.f);
  float2 ev = (float2)(0.f), od = (float2)(0.f);
  FIR_TAPS(if (FIR_UP == 2) {
    if (u & 1) od += w * vload2(0, xr + ((u + 1) >> 1));
    else ev += w * vload2(0, xr + (u >> 1));
  } else if (FIR_DOWN == 2) {
    acc += w * vload8(0, xr + u).even;
  } else {
    acc += w * vload4(0, xr + u);
  })
  if (FIR_UP == 2) acc = (float4)(ev.s0, od.s0, ev.s1, od.s1);
  return acc;
}

// upfirdn2d with up == 1 (any down), or up == 2 with down == 1 (e.g. the adjoint of a blur with
// down == 2: the zero-inserted input xu[2i] = x[i] is never built; each tap reads only the rows /
// columns of its parity). kk holds the taps in correlation order (the host flips for convolution).
// Interior blocks of 16 outputs keep all taps in one float16 accumulator (one load + one FMA per
// tap; down == 2 reads two vectors and keeps the even lanes, up == 2 sums the taps of each output
// parity into a float8 and interleaves); the row ends go point by point.
// One tap of a 16-output block starting at input column u of row xr (up == 2: the 8 outputs of
// each parity; down == 2: the even lanes of 32 columns).
#define FIR_TAP16(acc, ev, od, u)                                      \
  if (FIR_UP == 2) {                                                   \
    if ((u) & 1) od += w * vload8(0, xr + (((u) + 1) >> 1));           \
    else ev += w * vload8(0, xr + ((u) >> 1));                         \
  } else if (FIR_DOWN == 2) {                                          \
    acc += w * (float16)(vload16(0, xr + (u)).even, vload16(0, xr + (u) + 16).even); \
  } else {                                                             \
    acc += w * vload16(0, xr + (u));                                   \
  }
#define FIR_INTERLEAVE(acc, ev, od)                                                                              \
  if (FIR_UP == 2)                                                                                               \
    acc = (float16)(ev.s0, od.s0, ev.s1, od.s1, ev.s2, od.s2, ev.s3, od.s3, ev.s4, od.s4, ev.s5, od.s5, ev.s6, \
                    od.s6, ev.s7, od.s7);


#ifdef FIR_SEP
// Lanes k .. k + 15 of the 32 lanes (lo, hi), k a constant after unrolling (k <= 4).
inline float16 lane_shift(float16 lo, float16 hi, int k) {
  switch (k) {
    case 0: return lo;
    case 1: return (float16)(lo.s1234, lo.s5678, lo.s9abc, lo.sdef, hi.s0);
    case 2: return (float16)(lo.s2345, lo.s6789, lo.sabcd, lo.sef, hi.s01);
    case 3: return (float16)(lo.s3456, lo.s789a, lo.sbcde, lo.sf, hi.s012);
    default: return (float16)(lo.s4567, lo.s89ab, lo.scdef, hi.s0123);
  }
}
// V = the vertical taps' sum of the 16 input columns from c of output row oy (rows past the
// plane's edges are zero: skipped)
#define FIR_VSUM(V, c)                                                   \
  {                                                                      \
    V = (float16)(0.f);                                                  \
    _Pragma("unroll") for (int ky = 0; ky < FIR_KH; ++ky) {              \
      const int iy = oy * FIR_DOWN + ky - py0;                           \
      if (iy < 0 || iy >= H) continue;                                   \
      V += wa[ky] * vload16(0, xp + iy * W + (c));                       \
    }                                                                    \
  }
// 16 outputs from the vertical sums of their 16 + 15 input columns (lo, hi): the horizontal taps
#define FIR_HSUM(lo, hi) (FIR_HTAP(lo, hi, 0) + FIR_HTAP(lo, hi, 1) + FIR_HTAP(lo, hi, 2) + FIR_HTAP(lo, hi, 3) + FIR_HTAP(lo, hi, 4))
#define FIR_HTAP(lo, hi, k) ((k) < FIR_KW ? wb[(k) < FIR_KW ? (k) : 0] * lane_shift(lo, hi, k) : (float16)(0.f))
#endif

// sep (-DFIR_SEP, up == 1, a rank-1 filter kk[ky][kx] = sep[ky] * sep[FIR_KH + kx]): the
// interior runs as a vertical pass (KH loads per 16 columns) and a horizontal one on lane shifts
// (KW FMAs; down == 2: on their even lanes), instead of KH x KW loads and FMAs per 16 outputs.
__kernel __attribute__((reqd_work_group_size(1, 1, 1))) void fir_rows(long rows, int chunk, __global const float* x,
                                                                      int H, int W, __global const float* kk,
                                                                      int px0, int py0, int OH, int OW,
                                                                      __global float* y, __global const float* sep) {
  long r0 = (long)get_global_id(0) * chunk;
  long r1 = min(r0 + chunk, rows);
#ifdef FIR_SEP
  float wa[FIR_KH], wb[FIR_KW];
#pragma unroll
  for (int i = 0; i < FIR_KH; ++i) wa[i] = sep[i];
#pragma unroll
  for (int i = 0; i < FIR_KW; ++i) wb[i] = sep[FIR_KH + i];
#endif
  // interior: [lo, hi) for the first output of a 16-wide block (hi4: 4-wide), every read in the row
  int lo, hi, hi4;
  if (FIR_UP == 2) {  // ox0 >= px0 and (ox0 + kw - px0) / 2 + V / 2 - 1 <= W - 1
    lo = px0;
    hi = 2 * (W - 8) - FIR_KW + px0 + 2;
    hi4 = 2 * (W - 2) - FIR_KW + px0 + 2;
  } else if (FIR_DOWN <= 2) {  // ox0 * down >= px0 and ox0 * down + kw - 1 - px0 + (V * down - 1) <= W - 1
    lo = (px0 + FIR_DOWN - 1) / FIR_DOWN;
    int last = W - 1 - (FIR_KW - 1 - px0) - (16 * FIR_DOWN - 1);
    int last4 = W - 1 - (FIR_KW - 1 - px0) - (4 * FIR_DOWN - 1);
    hi = last < 0 ? 0 : last / FIR_DOWN + 1;
    hi4 = last4 < 0 ? 0 : last4 / FIR_DOWN + 1;
  } else {
    lo = hi = hi4 = 0;
  }
  if (lo < 0) lo = 0;
  // input columns between consecutive 16-output blocks
  const int BSTEP = FIR_UP == 2 ? 16 : 16 * FIR_DOWN;
  for (long r = r0; r < r1; ++r) {
    long plane = r / OH;
    int oy = (int)(r % OH);
    __global const float* xp = x + plane * H * W;
    __global float* yr = y + r * OW;
    int ox = 0;
    for (; ox < OW && ox < lo; ++ox) yr[ox] = fir_point(xp, H, W, kk, px0, py0, oy, ox);
#if defined(FIR_SEP) && FIR_DOWN == 2
    // ox >= lo here; block [ox, ox + 16) reads the vertical sums of columns u .. u + 47, u = 2 ox - px0;
    // tap kx takes the even lanes of the 32 from u + kx
    for (; ox + 16 <= OW && 2 * ox - px0 + 48 <= W; ox += 16) {
      const int u = 2 * ox - px0;
      float16 v0, v1, v2;
      FIR_VSUM(v0, u) FIR_VSUM(v1, u + 16) FIR_VSUM(v2, u + 32)
      float16 acc = (float16)(0.f);
#pragma unroll
      for (int kx = 0; kx < FIR_KW; ++kx)
        acc += wb[kx] * (float16)(lane_shift(v0, v1, kx).even, lane_shift(v1, v2, kx).even);
      vstore16(acc, 0, yr + ox);
    }
#elif defined(FIR_SEP)
    // ox >= px0 here; block [ox, ox + 16) reads the vertical sums of columns u .. u + 31, u = ox - px0
    for (; ox + 64 <= OW && ox - px0 + 80 <= W; ox += 64) {  // four blocks: independent chains
      const int u = ox - px0;
      float16 v0, v1, v2, v3, v4;
      FIR_VSUM(v0, u) FIR_VSUM(v1, u + 16) FIR_VSUM(v2, u + 32) FIR_VSUM(v3, u + 48) FIR_VSUM(v4, u + 64)
      vstore16(FIR_HSUM(v0, v1), 0, yr + ox);
      vstore16(FIR_HSUM(v1, v2), 0, yr + ox + 16);
      vstore16(FIR_HSUM(v2, v3), 0, yr + ox + 32);
      vstore16(FIR_HSUM(v3, v4), 0, yr + ox + 48);
    }
    for (; ox + 16 <= OW && ox - px0 + 32 <= W; ox += 16) {
      const int u = ox - px0;
      float16 v0, v1;
      FIR_VSUM(v0, u) FIR_VSUM(v1, u + 16)
      vstore16(FIR_HSUM(v0, v1), 0, yr + ox);
    }
#endif
    // four blocks at once: four independent FMA chains (one chain is latency-bound)
    for (; ox + 64 <= OW && ox + 48 < hi; ox += 64) {
      float16 a0 = (float16)(0.f), a1 = a0, a2 = a0, a3 = a0;
      float8 e0 = (float8)(0.f), e1 = e0, e2 = e0, e3 = e0, o0 = e0, o1 = e0, o2 = e0, o3 = e0;
      FIR_TAPS(FIR_TAP16(a0, e0, o0, u) FIR_TAP16(a1, e1, o1, u + BSTEP) FIR_TAP16(a2, e2, o2, u + 2 * BSTEP)
                   FIR_TAP16(a3, e3, o3, u + 3 * BSTEP))
      FIR_INTERLEAVE(a0, e0, o0)
      FIR_INTERLEAVE(a1, e1, o1)
      FIR_INTERLEAVE(a2, e2, o2)
      FIR_INTERLEAVE(a3, e3, o3)
      vstore16(a0, 0, yr + ox);
      vstore16(a1, 0, yr + ox + 16);
      vstore16(a2, 0, yr + ox + 32);
      vstore16(a3, 0, yr + ox + 48);
    }
    // 16-wide blocks; the last one is shifted left to end where the interior ends (or at the row
    // end), overlapping the one before it with the same values, instead of 4-wide blocks and
    // points (narrow rows spent most of their time there)
    const int slast = min(hi - 1, OW - 16);
    for (; slast >= lo && ox < slast + 16;) {
      if (ox > slast) ox = slast;
      float16 a0 = (float16)(0.f);
      float8 e0 = (float8)(0.f), o0 = e0;
      FIR_TAPS(FIR_TAP16(a0, e0, o0, u))
      FIR_INTERLEAVE(a0, e0, o0)
      vstore16(a0, 0, yr + ox);
      ox += 16;
    }
    for (; ox + 4 <= OW && ox < hi4; ox += 4)
      vstore4(fir_block4(xp, H, W, kk, px0, py0, oy, ox), 0, yr + ox);
    for (; ox < OW; ++ox) yr[ox] = fir_point(xp, H, W, kk, px0, py0, oy, ox);
  }
}

#endif  // FIR_KH

// One output of bilinear2x_rows: column ox of the output row between input rows a and b.
inline float bilinear_point(__global const float* a, __global const float* b, int W, float ly, int ox) {
  int x0, x1;
  float lx;
  taps(ox, W, &x0, &x1, &lx);
  float top = (1.f - lx) * a[x0] + lx * a[x1];
  float bot = (1.f - lx) * b[x0] + lx * b[x1];
  return (1.f - ly) * top + ly * bot;
}

// Interior blocks of 8 input columns (16 outputs): even outputs 2i take 0.25 x[i-1] + 0.75 x[i],
// odd ones 0.75 x[i] + 0.25 x[i+1] (the taps' weights, exactly); the row ends use taps().
__kernel __attribute__((reqd_work_group_size(1, 1, 1))) void bilinear2x_rows(long rows, int chunk,
                                                                             __global const float* x, int H, int W,
                                                                             __global float* y) {
  long r0 = (long)get_global_id(0) * chunk;
  long r1 = min(r0 + chunk, rows);
  const int OH = 2 * H, OW = 2 * W;
  for (long r = r0; r < r1; ++r) {
    long plane = r / OH;
    int oy = (int)(r % OH);
    int y0, y1;
    float ly;
    taps(oy, H, &y0, &y1, &ly);
    __global const float* a = x + (plane * H + y0) * W;
    __global const float* b = x + (plane * H + y1) * W;
    __global float* o = y + r * OW;
    int ox = 0;
    for (; ox < OW; ++ox) {
      if (ox >= 2 && (ox & 1) == 0 && (ox >> 1) + 9 <= W) break;  // a vector block can start here
      o[ox] = bilinear_point(a, b, W, ly, ox);
    }
    // the last block shifted left to the last full start (overlapping the one before it with
    // the same values) instead of points up to the row end
    const int last = 2 * (W - 9);
    for (; ox >= 2 && last >= 2 && ox < last + 16; ox += 16) {
      if (ox > last) ox = last;
      const int i = ox >> 1;
      float8 am = vload8(0, a + i - 1), a0 = vload8(0, a + i), ap = vload8(0, a + i + 1);
      float8 bm = vload8(0, b + i - 1), b0 = vload8(0, b + i), bp = vload8(0, b + i + 1);
      float8 te = 0.25f * am + 0.75f * a0, to = 0.75f * a0 + 0.25f * ap;
      float8 be = 0.25f * bm + 0.75f * b0, bo = 0.75f * b0 + 0.25f * bp;
      float8 e = (1.f - ly) * te + ly * be, d = (1.f - ly) * to + ly * bo;
      vstore16((float16)(e.s0, d.s0, e.s1, d.s1, e.s2, d.s2, e.s3, d.s3, e.s4, d.s4, e.s5, d.s5, e.s6, d.s6, e.s7, d.s7),
               0, o + ox);
    }
    for (; ox < OW; ++ox) {
      o[ox] = bilinear_point(a, b, W, ly, ox);
    }
  }
}

// y[r] = x[r ^ 1] for rows of `row` floats: swaps the two samples of every pair (SEMM's swap()).
__kernel void swap_pairs(long total, int chunk, __global const float* x, long row, __global float* y) {
  long i0 = (long)get_global_id(0) * chunk;
  long i1 = min(i0 + chunk, total);
  for (long i = i0; i < i1; ++i) {
    long r = i / row;
    y[i] = x[(r ^ 1) * row + i % row];
  }
}

// Row form of the bilinear adjoint: one work-item owns input row iy and gathers the (at most four)
// output rows and columns that read it, with the same weights as bilinear2x. One input column's
// horizontal adjoint of one output row, every weight from taps():
inline float bilinear_adjoint_point(__global const float* gr, int W, int ix) {
  const int OW = 2 * W;
  float s = 0.f;
  for (int ox = max(2 * ix - 2, 0); ox <= min(2 * ix + 2, OW - 1); ++ox) s += tap_weight(ox, W, ix) * gr[ox];
  return s;
}
// Input row iy gathers from the (at most 4) output rows with a nonzero weight: their weighted sum
// is formed first, per block of 32 output columns (two vectors), then the horizontal adjoint of
// that sum (input column i takes 0.25 g[2i-1] + 0.75 g[2i] + 0.75 g[2i+1] + 0.25 g[2i+2]) as
// even/odd lanes and one-lane shifts, 16 inputs per store; the row ends go point by point.
__kernel __attribute__((reqd_work_group_size(1, 1, 1))) void bilinear2x_adjoint_rows(long rows, int chunk,
                                                                                     __global const float* g, int H,
                                                                                     int W, __global float* gx) {
  long r0 = (long)get_global_id(0) * chunk;
  long r1 = min(r0 + chunk, rows);
  const int OH = 2 * H, OW = 2 * W;
  for (long r = r0; r < r1; ++r) {
    long plane = r / H;
    int iy = (int)(r % H);
    __global float* o = gx + r * W;
    // the contributing output rows, in ascending order (every element sums them in that order)
    __global const float* gr[4];
    float wy[4];
    int nr = 0;
    for (int oy = max(2 * iy - 2, 0); oy <= min(2 * iy + 2, OH - 1) && nr < 4; ++oy) {
      const float w = tap_weight(oy, H, iy);
      if (w == 0.f) continue;
      gr[nr] = g + (plane * OH + oy) * OW;
      wy[nr++] = w;
    }
    // one input column from every contributing row (the row ends)
#define BILINEAR_ADJOINT_POINT_ROWS(ix)                                             \
  {                                                                                 \
    float acc = 0.f;                                                                \
    for (int k = 0; k < nr; ++k) acc += wy[k] * bilinear_adjoint_point(gr[k], W, ix); \
    o[ix] = acc;                                                                    \
  }
    int ix = 0;
    for (; ix < W && ix < 1; ++ix) BILINEAR_ADJOINT_POINT_ROWS(ix)
    for (; ix + 16 < W; ix += 16) {  // reads g[2 ix - 1, 2 ix + 32] inside the row
      float16 v0 = (float16)(0.f), v1 = v0;
      float left = 0.f, right = 0.f;
      for (int k = 0; k < nr; ++k) {
        __global const float* q = gr[k] + 2 * ix;
        v0 += wy[k] * vload16(0, q);
        v1 += wy[k] * vload16(0, q + 16);
        left += wy[k] * q[-1];
        right += wy[k] * q[32];
      }
      const float16 e = (float16)(v0.even, v1.even), d = (float16)(v0.odd, v1.odd);
      const float16 dm = (float16)(left, d.s0123, d.s4567, d.s89ab, d.scde);  // g[2i - 1]
      const float16 ep = (float16)(e.s1234, e.s5678, e.s9abc, e.sdef, right);  // g[2i + 2]
      vstore16(0.75f * (e + d) + 0.25f * (dm + ep), 0, o + ix);
    }
    // 8-column blocks, the last one shifted left to end at column W - 2 (overlapping the one
    // before it with the same values); column W - 1 has the edge weights
    for (int last = W - 9; ix < W - 1 && last >= 1;) {
      if (ix > last) ix = last;
      float16 v = (float16)(0.f);
      float left = 0.f, right = 0.f;
      for (int k = 0; k < nr; ++k) {
        __global const float* q = gr[k] + 2 * ix;
        v += wy[k] * vload16(0, q);
        left += wy[k] * q[-1];
        right += wy[k] * q[16];
      }
      const float8 e = v.even, d = v.odd;
      const float8 dm = (float8)(left, d.s0123, d.s456), ep = (float8)(e.s1234, e.s567, right);
      vstore8(0.75f * (e + d) + 0.25f * (dm + ep), 0, o + ix);
      ix += 8;
    }
    for (; ix < W; ++ix) BILINEAR_ADJOINT_POINT_ROWS(ix)
#undef BILINEAR_ADJOINT_POINT_ROWS
  }
}
