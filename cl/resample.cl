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

// Tensors viewed as (outer, mid, inner): dst[o, d_off + m, :] = src[o, s_off + m, :], m < len.
__kernel void copy_block(long total, int chunk, __global const float* src, long s_mid, long s_off,
                         __global float* dst, long d_mid, long d_off, long len, long inner) {
  long i0 = (long)get_global_id(0) * chunk;
  long i1 = min(i0 + chunk, total);
  for (long i = i0; i < i1; ++i) {
    long in = i % inner, t = i / inner;
    long m = t % len, o = t / len;
    dst[(o * d_mid + d_off + m) * inner + in] = src[(o * s_mid + s_off + m) * inner + in];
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

// ---- CPU-shaped row kernels: one work-item owns whole output rows and accumulates tap by tap
// over clamped column ranges, so the inner loops are branch-free streams. ----

inline int ceil_div_pos(int a, int b) { return a <= 0 ? 0 : (a + b - 1) / b; }

// upfirdn2d with up == 1 (any down), or up == 2 with down == 1 (e.g. the adjoint of a blur with
// down == 2: the zero-inserted input xu[2i] = x[i] is never built; each tap reads only the rows /
// columns of its parity). kk holds the taps in correlation order (the host flips for convolution).
__kernel void fir_rows(long rows, int chunk, __global const float* x, int H, int W, __global const float* kk, int kh,
                       int kw, int up, int down, int px0, int py0, int OH, int OW, __global float* y) {
  long r0 = (long)get_global_id(0) * chunk;
  long r1 = min(r0 + chunk, rows);
  for (long r = r0; r < r1; ++r) {
    long plane = r / OH;
    int oy = (int)(r % OH);
    __global float* yr = y + r * OW;
    for (int ox = 0; ox < OW; ++ox) yr[ox] = 0.f;
    for (int ky = 0; ky < kh; ++ky) {
      int t = oy * down + ky - py0;  // row of the (zero-inserted when up == 2) input
      if (t < 0 || (up == 2 && (t & 1))) continue;
      int iy = up == 2 ? t >> 1 : t;
      if (iy >= H) continue;
      __global const float* xr = x + (plane * H + iy) * W;
      for (int kx = 0; kx < kw; ++kx) {
        float w = kk[ky * kw + kx];
        int off = kx - px0;
        if (up == 2) {  // output ox takes x[(ox + off) / 2] when ox + off is even
          int lo = max(0, -off);
          if ((lo + off) & 1) ++lo;
          int hi = min(OW - 1, 2 * (W - 1) - off);
          for (int ox = lo; ox <= hi; ox += 2) yr[ox] += w * xr[(ox + off) >> 1];
          continue;
        }
        int lo = ceil_div_pos(px0 - kx, down);
        int hiv = W - 1 + px0 - kx;
        if (hiv < 0) continue;
        int hi = min(OW - 1, hiv / down);
        if (down == 1)
          for (int ox = lo; ox <= hi; ++ox) yr[ox] += w * xr[ox + off];
        else
          for (int ox = lo; ox <= hi; ++ox) yr[ox] += w * xr[ox * down + off];
      }
    }
  }
}

__kernel void bilinear2x_rows(long rows, int chunk, __global const float* x, int H, int W, __global float* y) {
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
    for (int ox = 0; ox < OW; ++ox) {
      int x0, x1;
      float lx;
      taps(ox, W, &x0, &x1, &lx);
      float top = (1.f - lx) * a[x0] + lx * a[x1];
      float bot = (1.f - lx) * b[x0] + lx * b[x1];
      o[ox] = (1.f - ly) * top + ly * bot;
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
// output rows and columns that read it, with the same weights as bilinear2x.
__kernel void bilinear2x_adjoint_rows(long rows, int chunk, __global const float* g, int H, int W, __global float* gx) {
  long r0 = (long)get_global_id(0) * chunk;
  long r1 = min(r0 + chunk, rows);
  const int OH = 2 * H, OW = 2 * W;
  for (long r = r0; r < r1; ++r) {
    long plane = r / H;
    int iy = (int)(r % H);
    __global float* o = gx + r * W;
    for (int ix = 0; ix < W; ++ix) o[ix] = 0.f;
    for (int oy = max(2 * iy - 2, 0); oy <= min(2 * iy + 2, OH - 1); ++oy) {
      float wy = tap_weight(oy, H, iy);
      if (wy == 0.f) continue;
      __global const float* gr = g + (plane * OH + oy) * OW;
      for (int ox = 0; ox < OW; ++ox) {  // scatter within the owned row: each ox feeds x0 and x1
        int x0, x1;
        float lx;
        taps(ox, W, &x0, &x1, &lx);
        float v = wy * gr[ox];
        o[x0] += (1.f - lx) * v;
        o[x1] += lx * v;
      }
    }
  }
}
