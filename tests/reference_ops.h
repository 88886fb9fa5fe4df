// Plain double-precision host references for every op (forward only; gradients of these are
// taken by central finite differences in the tests). Written from the PyTorch definitions,
// independently of the kernels.
#pragma once
#include <algorithm>
#include <cmath>
#include <functional>
#include <stdexcept>
#include <vector>

#include "host/tensor.h"

namespace semm::ref {

using Vec = std::vector<double>;
struct T {
  Shape shape;
  Vec v;
  int64_t dim(int i) const { return shape[size_t(i)]; }
};

inline int64_t prod(const Shape& s) {
  int64_t n = 1;
  for (auto d : s) n *= d;
  return n;
}

// Broadcast (N, C, S) exactly like ops: trailing axes padded with 1.
inline void ncs(const Shape& s, int64_t& n, int64_t& c, int64_t& sp) {
  int64_t d[4] = {1, 1, 1, 1};
  for (size_t i = 0; i < s.size(); ++i) d[i] = s[i];
  n = d[0], c = d[1], sp = d[2] * d[3];
}

inline T binary(const T& a, const T& b, const std::function<double(double, double)>& f) {
  Shape o(a.shape.size());
  for (size_t i = 0; i < o.size(); ++i) o[i] = std::max(a.shape[i], b.shape[i]);
  int64_t N, C, S, an, ac, as, bn, bc, bs;
  ncs(o, N, C, S);
  ncs(a.shape, an, ac, as);
  ncs(b.shape, bn, bc, bs);
  T r{o, Vec(size_t(prod(o)))};
  for (int64_t n = 0; n < N; ++n)
    for (int64_t c = 0; c < C; ++c)
      for (int64_t s = 0; s < S; ++s) {
        double x = a.v[size_t(((an > 1 ? n : 0) * ac + (ac > 1 ? c : 0)) * as + (as > 1 ? s : 0))];
        double y = b.v[size_t(((bn > 1 ? n : 0) * bc + (bc > 1 ? c : 0)) * bs + (bs > 1 ? s : 0))];
        r.v[size_t((n * C + c) * S + s)] = f(x, y);
      }
  return r;
}

inline T unary(const T& a, const std::function<double(double)>& f) {
  T r = a;
  for (auto& x : r.v) x = f(x);
  return r;
}

inline T sum_to(const T& a, const Shape& o) {
  int64_t N, C, S, on, oc, os;
  ncs(a.shape, N, C, S);
  ncs(o, on, oc, os);
  T r{o, Vec(size_t(prod(o)), 0.0)};
  for (int64_t n = 0; n < N; ++n)
    for (int64_t c = 0; c < C; ++c)
      for (int64_t s = 0; s < S; ++s)
        r.v[size_t(((on > 1 ? n : 0) * oc + (oc > 1 ? c : 0)) * os + (os > 1 ? s : 0))] += a.v[size_t((n * C + c) * S + s)];
  return r;
}

inline T bias_lrelu(const T& x, const T* b, double slope, double gain) {
  int64_t N, C, S;
  ncs(x.shape, N, C, S);
  T r = x;
  for (int64_t i = 0; i < prod(x.shape); ++i) {
    double v = x.v[size_t(i)] + (b ? b->v[size_t((i / S) % C)] : 0.0);
    r.v[size_t(i)] = (v > 0 ? v : v * slope) * gain;
  }
  return r;
}

inline T normalize_channels(const T& x, double eps) {
  int64_t N, C, S;
  ncs(x.shape, N, C, S);
  T r = x;
  for (int64_t n = 0; n < N; ++n)
    for (int64_t s = 0; s < S; ++s) {
      double q = 0;
      for (int64_t c = 0; c < C; ++c) q += x.v[size_t((n * C + c) * S + s)] * x.v[size_t((n * C + c) * S + s)];
      for (int64_t c = 0; c < C; ++c) r.v[size_t((n * C + c) * S + s)] /= std::sqrt(q + eps);
    }
  return r;
}

inline T matmul(const T& a, const T& b, bool ta, bool tb) {
  bool bat = a.shape.size() == 3;
  int64_t B = bat ? a.dim(0) : 1, o = bat ? 1 : 0;
  int64_t ar = a.dim(int(o)), ac = a.dim(int(o) + 1), br = b.dim(int(o)), bc = b.dim(int(o) + 1);
  int64_t M = ta ? ac : ar, K = ta ? ar : ac, N = tb ? br : bc;
  T r{bat ? Shape{B, M, N} : Shape{M, N}, Vec(size_t(B * M * N), 0.0)};
  for (int64_t q = 0; q < B; ++q)
    for (int64_t m = 0; m < M; ++m)
      for (int64_t n = 0; n < N; ++n) {
        double s = 0;
        for (int64_t k = 0; k < K; ++k)
          s += a.v[size_t(q * ar * ac + (ta ? k * ac + m : m * ac + k))] * b.v[size_t(q * br * bc + (tb ? n * bc + k : k * bc + n))];
        r.v[size_t((q * M + m) * N + n)] = s;
      }
  return r;
}

inline T conv2d(const T& x, const T& w, int stride, int pad) {
  int64_t N = x.dim(0), C = x.dim(1), H = x.dim(2), W = x.dim(3), O = w.dim(0), kh = w.dim(2), kw = w.dim(3);
  int64_t OH = (H + 2 * pad - kh) / stride + 1, OW = (W + 2 * pad - kw) / stride + 1;
  T r{{N, O, OH, OW}, Vec(size_t(N * O * OH * OW), 0.0)};
  for (int64_t n = 0; n < N; ++n)
    for (int64_t o = 0; o < O; ++o)
      for (int64_t oy = 0; oy < OH; ++oy)
        for (int64_t ox = 0; ox < OW; ++ox) {
          double s = 0;
          for (int64_t c = 0; c < C; ++c)
            for (int64_t ky = 0; ky < kh; ++ky)
              for (int64_t kx = 0; kx < kw; ++kx) {
                int64_t iy = oy * stride - pad + ky, ix = ox * stride - pad + kx;
                if (iy < 0 || iy >= H || ix < 0 || ix >= W) continue;
                s += x.v[size_t(((n * C + c) * H + iy) * W + ix)] * w.v[size_t(((o * C + c) * kh + ky) * kw + kx)];
              }
          r.v[size_t(((n * O + o) * OH + oy) * OW + ox)] = s;
        }
  return r;
}

// torch conv_transpose2d, scatter form: out[n,o,s*iy-p+ky, s*ix-p+kx] += x[n,i,iy,ix] w[i,o,ky,kx]
inline T conv_transpose2d(const T& x, const T& w, int stride, int pad, int outpad) {
  int64_t N = x.dim(0), I = x.dim(1), H = x.dim(2), W = x.dim(3), O = w.dim(1), kh = w.dim(2), kw = w.dim(3);
  int64_t OH = (H - 1) * stride - 2 * pad + kh + outpad, OW = (W - 1) * stride - 2 * pad + kw + outpad;
  T r{{N, O, OH, OW}, Vec(size_t(N * O * OH * OW), 0.0)};
  for (int64_t n = 0; n < N; ++n)
    for (int64_t i = 0; i < I; ++i)
      for (int64_t iy = 0; iy < H; ++iy)
        for (int64_t ix = 0; ix < W; ++ix)
          for (int64_t o = 0; o < O; ++o)
            for (int64_t ky = 0; ky < kh; ++ky)
              for (int64_t kx = 0; kx < kw; ++kx) {
                int64_t y = stride * iy - pad + ky, xx = stride * ix - pad + kx;
                if (y < 0 || y >= OH || xx < 0 || xx >= OW) continue;
                r.v[size_t(((n * O + o) * OH + y) * OW + xx)] +=
                    x.v[size_t(((n * I + i) * H + iy) * W + ix)] * w.v[size_t(((i * O + o) * kh + ky) * kw + kx)];
              }
  return r;
}

// sum over images of gy (x) input patches
inline T conv2d_weight_grad(const T& x, const T& gy, const Shape& ws, int stride, int pad) {
  int64_t N = x.dim(0), C = x.dim(1), H = x.dim(2), W = x.dim(3), O = ws[0], kh = ws[2], kw = ws[3];
  int64_t OH = gy.dim(2), OW = gy.dim(3);
  T r{ws, Vec(size_t(prod(ws)), 0.0)};
  for (int64_t n = 0; n < N; ++n)
    for (int64_t o = 0; o < O; ++o)
      for (int64_t c = 0; c < C; ++c)
        for (int64_t ky = 0; ky < kh; ++ky)
          for (int64_t kx = 0; kx < kw; ++kx) {
            double s = 0;
            for (int64_t oy = 0; oy < OH; ++oy)
              for (int64_t ox = 0; ox < OW; ++ox) {
                int64_t iy = oy * stride - pad + ky, ix = ox * stride - pad + kx;
                if (iy < 0 || iy >= H || ix < 0 || ix >= W) continue;
                s += gy.v[size_t(((n * O + o) * OH + oy) * OW + ox)] * x.v[size_t(((n * C + c) * H + iy) * W + ix)];
              }
            r.v[size_t(((o * C + c) * kh + ky) * kw + kx)] += s;
          }
  return r;
}

inline T pad_reflect(const T& x, int l, int rr, int t, int b) {
  int64_t P = x.dim(0) * x.dim(1), H = x.dim(2), W = x.dim(3), OH = H + t + b, OW = W + l + rr;
  auto refl = [](int64_t i, int64_t n) { return i < 0 ? -i : (i >= n ? 2 * n - 2 - i : i); };
  T r{{x.dim(0), x.dim(1), OH, OW}, Vec(size_t(P * OH * OW))};
  for (int64_t p = 0; p < P; ++p)
    for (int64_t y = 0; y < OH; ++y)
      for (int64_t xx = 0; xx < OW; ++xx)
        r.v[size_t((p * OH + y) * OW + xx)] = x.v[size_t((p * H + refl(y - t, H)) * W + refl(xx - l, W))];
  return r;
}

// upfirdn2d_native: zero-insert, pad (negative crops), true convolution with k, downsample
inline T upfirdn2d(const T& x, const std::vector<float>& k, int kh, int kw, int up, int down, int px0, int px1, int py0,
                   int py1) {
  int64_t P = x.dim(0) * x.dim(1), H = x.dim(2), W = x.dim(3);
  int64_t UH = H * up + py0 + py1, UW = W * up + px0 + px1;
  std::vector<double> u(size_t(UH * UW));
  int64_t OH = (UH - kh) / down + 1, OW = (UW - kw) / down + 1;
  T r{{x.dim(0), x.dim(1), OH, OW}, Vec(size_t(P * OH * OW))};
  for (int64_t p = 0; p < P; ++p) {
    std::fill(u.begin(), u.end(), 0.0);
    for (int64_t iy = 0; iy < H; ++iy)
      for (int64_t ix = 0; ix < W; ++ix) {
        int64_t y = iy * up + py0, xx = ix * up + px0;
        if (y >= 0 && y < UH && xx >= 0 && xx < UW) u[size_t(y * UW + xx)] = x.v[size_t((p * H + iy) * W + ix)];
      }
    for (int64_t oy = 0; oy < OH; ++oy)
      for (int64_t ox = 0; ox < OW; ++ox) {
        double s = 0;  // correlation with the flipped kernel = convolution
        for (int ky = 0; ky < kh; ++ky)
          for (int kx = 0; kx < kw; ++kx)
            s += u[size_t((oy * down + ky) * UW + ox * down + kx)] * k[size_t((kh - 1 - ky) * kw + (kw - 1 - kx))];
        r.v[size_t((p * OH + oy) * OW + ox)] = s;
      }
  }
  return r;
}

inline T bilinear2x(const T& x) {
  int64_t P = x.dim(0) * x.dim(1), H = x.dim(2), W = x.dim(3);
  auto tap = [](int64_t o, int64_t n, int64_t& a, int64_t& b, double& l) {
    double src = std::max((double(o) + 0.5) / 2.0 - 0.5, 0.0);
    a = int64_t(std::floor(src));
    b = std::min(a + 1, n - 1);
    l = src - double(a);
  };
  T r{{x.dim(0), x.dim(1), 2 * H, 2 * W}, Vec(size_t(P * 4 * H * W))};
  for (int64_t p = 0; p < P; ++p)
    for (int64_t oy = 0; oy < 2 * H; ++oy)
      for (int64_t ox = 0; ox < 2 * W; ++ox) {
        int64_t y0, y1, x0, x1;
        double ly, lx;
        tap(oy, H, y0, y1, ly);
        tap(ox, W, x0, x1, lx);
        auto at = [&](int64_t y, int64_t xx) { return x.v[size_t((p * H + y) * W + xx)]; };
        r.v[size_t((p * 2 * H + oy) * 2 * W + ox)] =
            (1 - ly) * ((1 - lx) * at(y0, x0) + lx * at(y0, x1)) + ly * ((1 - lx) * at(y1, x0) + lx * at(y1, x1));
      }
  return r;
}

inline T concat(const std::vector<T>& xs, int dim) {
  Shape s = xs[0].shape;
  int64_t outer = dim == 0 ? 1 : s[0], inner = 1;
  for (size_t i = size_t(dim) + 1; i < s.size(); ++i) inner *= s[i];
  T r;
  s[size_t(dim)] = 0;
  for (auto& x : xs) s[size_t(dim)] += x.shape[size_t(dim)];
  r.shape = s;
  for (int64_t o = 0; o < outer; ++o)
    for (auto& x : xs) {
      int64_t blk = x.shape[size_t(dim)] * inner;
      r.v.insert(r.v.end(), x.v.begin() + o * blk, x.v.begin() + (o + 1) * blk);
    }
  return r;
}

inline T narrow(const T& x, int dim, int64_t start, int64_t len) {
  Shape s = x.shape;
  int64_t outer = dim == 0 ? 1 : s[0], mid = s[size_t(dim)], inner = 1;
  for (size_t i = size_t(dim) + 1; i < s.size(); ++i) inner *= s[i];
  s[size_t(dim)] = len;
  T r{s, {}};
  for (int64_t o = 0; o < outer; ++o)
    r.v.insert(r.v.end(), x.v.begin() + (o * mid + start) * inner, x.v.begin() + (o * mid + start + len) * inner);
  return r;
}

inline T flip_w(const T& x) {
  T r = x;
  int64_t W = x.shape.back(), rows = prod(x.shape) / W;
  for (int64_t i = 0; i < rows; ++i)
    for (int64_t j = 0; j < W; ++j) r.v[size_t(i * W + j)] = x.v[size_t(i * W + W - 1 - j)];
  return r;
}

}  // namespace semm::ref
