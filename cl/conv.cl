// im2col / col2im for the GEMM-based convolution (zero padding, PyTorch cross-correlation).
// col has shape (G, K = C*kh*kw, P = OH*OW) for G images starting at image n0.
// Each work-item writes `chunk` consecutive outputs (CPU: few long chunks; GPU: chunk 1).

__kernel void im2col(long total, int chunk, __global const float* x, long n0, int C, int H, int W, int kh, int kw,
                     int stride, int pad, int OH, int OW, __global float* col) {
  long i0 = (long)get_global_id(0) * chunk;
  long i1 = min(i0 + chunk, total);
  const int P = OH * OW, K = C * kh * kw;
  for (long i = i0; i < i1; ++i) {
    int p = (int)(i % P);
    long t = i / P;
    int k = (int)(t % K);
    long g = t / K;
    int kx = k % kw, ky = (k / kw) % kh, c = k / (kw * kh);
    int ox = p % OW, oy = p / OW;
    int iy = oy * stride - pad + ky, ix = ox * stride - pad + kx;
    float v = 0.f;
    if (iy >= 0 && iy < H && ix >= 0 && ix < W) v = x[(((n0 + g) * C + c) * H + iy) * (long)W + ix];
    col[i] = v;
  }
}

// Gather adjoint of im2col: gx[n0+g, c, y, x] = sum of the col entries that read that pixel.
__kernel void col2im(long total, int chunk, __global const float* col, long n0, int C, int H, int W, int kh, int kw,
                     int stride, int pad, int OH, int OW, __global float* gx) {
  long i0 = (long)get_global_id(0) * chunk;
  long i1 = min(i0 + chunk, total);
  const int P = OH * OW, K = C * kh * kw;
  for (long i = i0; i < i1; ++i) {
    int xx = (int)(i % W);
    long t = i / W;
    int yy = (int)(t % H);
    t /= H;
    int c = (int)(t % C);
    long g = t / C;
    float acc = 0.f;
    for (int ky = 0; ky < kh; ++ky) {
      int ny = yy + pad - ky;
      if (ny < 0 || ny % stride) continue;
      int oy = ny / stride;
      if (oy >= OH) continue;
      for (int kx = 0; kx < kw; ++kx) {
        int nx = xx + pad - kx;
        if (nx < 0 || nx % stride) continue;
        int ox = nx / stride;
        if (ox >= OW) continue;
        acc += col[(g * K + (c * kh + ky) * kw + kx) * (long)P + oy * OW + ox];
      }
    }
    gx[(n0 + g) * (long)C * H * W + ((long)c * H + yy) * W + xx] = acc;
  }
}

inline int ceil_div_pos(int a, int b) { return a <= 0 ? 0 : (a + b - 1) / b; }

// CPU-shaped: one work-item per column row (g, k, oy) of OW outputs.
__kernel void im2col_rows(long rows, int chunk, __global const float* x, long n0, int C, int H, int W, int kh, int kw,
                          int stride, int pad, int OH, int OW, __global float* col) {
  long r0 = (long)get_global_id(0) * chunk;
  long r1 = min(r0 + chunk, rows);
  const int K = C * kh * kw;
  for (long r = r0; r < r1; ++r) {
    int oy = (int)(r % OH);
    long t = r / OH;
    int k = (int)(t % K);
    long g = t / K;
    int kx = k % kw, ky = (k / kw) % kh, c = k / (kw * kh);
    __global float* o = col + r * OW;
    int iy = oy * stride - pad + ky;
    if (iy < 0 || iy >= H) {
      for (int ox = 0; ox < OW; ++ox) o[ox] = 0.f;
      continue;
    }
    __global const float* xr = x + (((n0 + g) * C + c) * H + iy) * (long)W;
    int lo = ceil_div_pos(pad - kx, stride);
    int hiv = W - 1 + pad - kx;
    int hi = hiv < 0 ? -1 : min(OW - 1, hiv / stride);
    for (int ox = 0; ox < min(lo, OW); ++ox) o[ox] = 0.f;
    if (stride == 1)
      for (int ox = lo; ox <= hi; ++ox) o[ox] = xr[ox - pad + kx];
    else
      for (int ox = lo; ox <= hi; ++ox) o[ox] = xr[ox * stride - pad + kx];
    for (int ox = max(hi + 1, lo); ox < OW; ++ox) o[ox] = 0.f;
  }
}

// One output element of the adjoint of im2col: its column entries added tap by tap, (ky, kx)
// ascending (the order col2im_rows uses for every element).
inline float col2im_point(__global const float* colg, long KS, int c, int yy, int xx, int kh, int kw, int stride,
                          int pad, int OH, int OW) {
  float acc = 0.f;
  for (int ky = 0; ky < kh; ++ky) {
    const int ny = yy + pad - ky;
    if (ny < 0 || ny % stride || ny / stride >= OH) continue;
    for (int kx = 0; kx < kw; ++kx) {
      const int nx = xx + pad - kx;
      if (nx < 0 || nx % stride || nx / stride >= OW) continue;
      acc += colg[((c * kh + ky) * kw + kx) * KS + (ny / stride) * OW + nx / stride];
    }
  }
  return acc;
}

// CPU-shaped adjoint of im2col: one work-item owns the image row (g, c, y) and adds the column
// entries that read it, tap by tap (deterministic order, no atomics). Entry (g, k, p) of col is
// at g GS + k KS + p: (GS, KS) = (K P, P) for col (G, K, P), (P, G P) for (K, G, P).
// Stride 2 goes in blocks of 32 outputs, 16 even and 16 odd columns: tap kx feeds the columns of
// parity (kx + pad) & 1 from 16 consecutive column entries, so each tap is one vector add and
// every element sums its taps in the same order as col2im_point (the block ends use it; rows
// under 96 columns keep the tap-by-tap row loop, which is faster there).
__kernel void col2im_rows(long rows, int chunk, __global const float* col, long GS, long KS, long n0, int C, int H,
                          int W, int kh, int kw, int stride, int pad, int OH, int OW, __global float* gx) {
  long r0 = (long)get_global_id(0) * chunk;
  long r1 = min(r0 + chunk, rows);
  for (long r = r0; r < r1; ++r) {
    int yy = (int)(r % H);
    long t = r / H;
    int c = (int)(t % C);
    long g = t / C;
    __global float* o = gx + (((n0 + g) * C + c) * H + yy) * (long)W;
    if (stride == 2 && W >= 96) {  // (narrower rows: too few interior blocks for the point-wise ends)
      __global const float* colg = col + g * GS;
      int x0 = 0;
      for (; x0 + 32 <= W; x0 += 32) {
        // the block is interior when every tap's 16 entries lie in [0, OW)
        if (x0 + pad - kw + 1 < 0 || (x0 + 1 + pad) / 2 + 15 >= OW) {
          for (int j = 0; j < 32; ++j) o[x0 + j] = col2im_point(colg, KS, c, yy, x0 + j, kh, kw, 2, pad, OH, OW);
          continue;
        }
        float16 e = (float16)(0.f), d = (float16)(0.f);
        for (int ky = 0; ky < kh; ++ky) {
          const int ny = yy + pad - ky;
          if (ny < 0 || (ny & 1) || ny / 2 >= OH) continue;
          __global const float* cr = colg + (c * kh + ky) * kw * KS + (ny / 2) * OW;
          for (int kx = 0; kx < kw; ++kx, cr += KS) {
            const int q = (kx + pad) & 1;
            const float16 v = vload16(0, cr + (x0 + q + pad - kx) / 2);
            if (q) d += v;
            else e += v;
          }
        }
        vstore16((float16)(e.s0, d.s0, e.s1, d.s1, e.s2, d.s2, e.s3, d.s3, e.s4, d.s4, e.s5, d.s5, e.s6, d.s6, e.s7, d.s7),
                 0, o + x0);
        vstore16((float16)(e.s8, d.s8, e.s9, d.s9, e.sa, d.sa, e.sb, d.sb, e.sc, d.sc, e.sd, d.sd, e.se, d.se, e.sf, d.sf),
                 0, o + x0 + 16);
      }
      for (; x0 < W; ++x0) o[x0] = col2im_point(colg, KS, c, yy, x0, kh, kw, 2, pad, OH, OW);
      continue;
    }
    for (int xx = 0; xx < W; ++xx) o[xx] = 0.f;
    for (int ky = 0; ky < kh; ++ky) {
      int ny = yy + pad - ky;
      if (ny < 0 || ny % stride) continue;
      int oy = ny / stride;
      if (oy >= OH) continue;
      for (int kx = 0; kx < kw; ++kx) {
        __global const float* cr = col + g * GS + ((c * kh + ky) * kw + kx) * KS + oy * OW;
        int lo = ceil_div_pos(pad - kx, stride);
        int hiv = W - 1 + pad - kx;
        if (hiv < 0) continue;
        int hi = min(OW - 1, hiv / stride);
        if (stride == 1)
          for (int ox = lo; ox <= hi; ++ox) o[ox - pad + kx] += cr[ox];
        else
          for (int ox = lo; ox <= hi; ++ox) o[ox * stride - pad + kx] += cr[ox];
      }
    }
  }
}

// dst[o][n*P + p] = src[n][o][p]: (N, O, P) -> (O, N*P). One work-item per (o, n) (CPU flavour: the
// small-plane weight and stride-2 input gradients).
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void gather_channels(int O, int P, int N, __global const float* src, __global float* dst) {
  const int o = get_global_id(0), n = get_global_id(1);
  __global const float* s = src + ((long)n * O + o) * P;
  __global float* d = dst + ((long)o * N + n) * P;
  for (int i = 0; i < P; ++i) d[i] = s[i];
}
