// Resampling and layout ops; each linear op's backward is its adjoint, recorded as an op whose
// own backward is the original op (so double backward works).
#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

#include "host/ops.h"

namespace semm::ops {

namespace {
using detail::elementwise_launch;
void check4(const Tensor& t, const char* what) {
  if (t.rank() != 4) throw std::invalid_argument(std::string(what) + " needs a 4-D tensor, got " + shape_str(t.shape()));
}

Tensor pad_reflect_adjoint(const Tensor& g, int left, int right, int top, int bottom, int H, int W);

// FIR taps live on the device once per distinct kernel: an upload per call would be a blocking
// write, i.e. a pipeline stall.
const Tensor& taps_on_device(const std::vector<float>& k) {
  static std::map<std::vector<float>, Tensor> cache;
  auto it = cache.find(k);
  if (it == cache.end()) it = cache.emplace(k, Tensor::from_host(k, {int64_t(k.size())})).first;
  return it->second;
}

// A rank-1 filter's factors, [a (kh) | b (kw)] with kk[i][j] = a[i] * b[j] to float rounding;
// empty when kk is not one (the CPU rows kernel then runs every tap of the 2-D filter).
std::vector<float> separable_factors(const std::vector<float>& kk, int kh, int kw) {
  size_t m = 0;
  for (size_t i = 1; i < kk.size(); ++i)
    if (std::fabs(kk[i]) > std::fabs(kk[m])) m = i;
  const int i0 = int(m) / kw, j0 = int(m) % kw;
  const double peak = kk[m];
  if (peak == 0.0) return {};
  std::vector<float> f(size_t(kh + kw));
  for (int i = 0; i < kh; ++i) f[size_t(i)] = kk[size_t(i * kw + j0)];
  for (int j = 0; j < kw; ++j) f[size_t(kh + j)] = float(double(kk[size_t(i0 * kw + j)]) / peak);
  for (int i = 0; i < kh; ++i)
    for (int j = 0; j < kw; ++j)
      if (std::fabs(double(f[size_t(i)]) * f[size_t(kh + j)] - kk[size_t(i * kw + j)]) > 1e-6 * std::fabs(peak)) return {};
  return f;
}

// The separable rows kernel on a private row (cl/fir_rows_buf_cpu.cl), which also takes up 2:
// rows of at most 160 columns (down 2: 96) with pads of 0..16. Against the register kernel
// (resample.cl's fir_rows: its row ends go point by point; up 2 on all 16 taps), in-run
// alternation, speed ratios: down 1 at 129 / 65 / 32 / 8 columns 1.4-1.5 / 1.8-3.4 / 3.6-4.7 /
// 4.0-4.8; down 2 at 64 1.7-2.1; up 2 from 128 / 64 / 32 / 8 columns 1.2-1.6 / 1.6-2.3 / 2.3-2.4
// / 2.1-2.3. Wider rows stay on the register kernel: down 1 at 256 ran 0.93-1.23, down 2 at 128
// and 256 0.75-0.91.
bool fir_buffered(int up, int down, int kw, int W, int px0, int px1) {
  if (kw > 5 || px0 < 0 || px0 > 16 || px1 < 0 || px1 > 16) return false;
  return up == 1 ? (down == 1 && W <= 160) || (down == 2 && W <= 96) : up == 2 && down == 1 && W <= 160;
}

size_t rows_per_item(long rows, long row_len) {
  return size_t(std::max<long>(1, std::min<long>(std::max<long>(1, rows / 16), (16384 + row_len - 1) / row_len)));
}
bool cpu_rows() { return Runtime::get().flavor() == KernelFlavor::Cpu; }

Tensor upfirdn2d_impl(const Tensor& x, const Tensor& kdev, const std::vector<float>& k, int kh, int kw, bool corr,
                      int up, int down, int px0, int px1, int py0, int py1) {
  check4(x, "upfirdn2d");
  int H = int(x.dim(2)), W = int(x.dim(3));
  int OH = (H * up + py0 + py1 - kh) / down + 1, OW = (W * up + px0 + px1 - kw) / down + 1;
  if (OH <= 0 || OW <= 0) throw std::invalid_argument("upfirdn2d: empty output for input " + shape_str(x.shape()));
  Tensor y = Tensor::empty({x.dim(0), x.dim(1), OH, OW});
  if (cpu_rows() && (up == 1 || (up == 2 && down == 1))) {
    std::vector<float> kk = k;  // correlation-order taps
    if (!corr) std::reverse(kk.begin(), kk.end());
    long rows = long(x.dim(0) * x.dim(1)) * OH;
    size_t chunk = rows_per_item(rows, std::max(1L, long(OW) / 4));  // vector blocks: ~64K outputs per item
    Runtime::get().set_profile_tag([&] {
      return "NC" + std::to_string(x.dim(0) * x.dim(1)) + " " + std::to_string(H) + "x" + std::to_string(W) + " k" +
             std::to_string(kh) + " up" + std::to_string(up) + " down" + std::to_string(down);
    });
    // taps and factors as build constants (a handful of builds: the SEMM blurs and their adjoints)
    const bool buf = fir_buffered(up, down, kw, W, px0, px1);
    const std::vector<float> sep =
        buf || (up == 1 && down <= 2 && kw <= 5) ? separable_factors(kk, kh, kw) : std::vector<float>{};
    const std::string opts = "-DFIR_KH=" + std::to_string(kh) + " -DFIR_KW=" + std::to_string(kw) +
                             " -DFIR_UP=" + std::to_string(up) + " -DFIR_DOWN=" + std::to_string(down) +
                             (sep.empty() ? "" : " -DFIR_SEP");
    const Tensor& taps = taps_on_device(kk);
    const size_t items = (size_t(rows) + chunk - 1) / chunk;
    // streaming stores on the private-row kernel's down-1 rows only. Training profile, serialised
    // launches, per 3 iterations: inputs 128, 64 and 32 wide 24-72 -> 17-52 ms, 129 and 65 wide
    // 19-50 -> 24-55 ms (a net gain); its up-2 rows 1.6-2.3x slower, the register kernel's 0.78x
    const int nt = int(up == 1 && down == 1 && Runtime::get().stream_stores(size_t(y.numel()) * 4));
    if (buf && !sep.empty())
      launch(Runtime::get().kernel("fir_rows_buf_cpu", "fir_rows_buf", opts), {items}, {1}, rows, int(chunk), x.mem(), H,
             W, px0, py0, OH, OW, y.mem(), taps_on_device(sep).mem(), nt);
    else
      launch(Runtime::get().kernel("resample", "fir_rows", opts), {items}, {1}, rows, int(chunk), x.mem(), H, W,
             taps.mem(), px0, py0, OH, OW, y.mem(), sep.empty() ? taps.mem() : taps_on_device(sep).mem());
  } else {
    long total = long(y.numel());
    auto [global, local, chunk] = elementwise_launch(total);
    launch(Runtime::get().kernel("resample", "upfirdn2d"), {global}, {local}, total, chunk, x.mem(), H, W, kdev.mem(),
           kh, kw, int(corr), up, down, px0, py0, OH, OW, y.mem());
  }
  // adjoint: swap up/down, flip the filter, pads from StyleGAN2-ADA's upfirdn2d gradient
  int gx0 = kw - px0 - 1, gx1 = W * up - OW * down + px0 - up + 1;
  int gy0 = kh - py0 - 1, gy1 = H * up - OH * down + py0 - up + 1;
  return record(y, "upfirdn2d", {x}, [=](const Tensor& g, const std::vector<bool>&) {
    Tensor gx = upfirdn2d_impl(g, kdev, k, kh, kw, !corr, down, up, gx0, gx1, gy0, gy1);
    if (gx.dim(2) != H || gx.dim(3) != W) throw std::logic_error("upfirdn2d adjoint size mismatch");
    return std::vector<Tensor>{gx};
  });
}

Tensor pad_reflect_impl(const Tensor& x, int left, int right, int top, int bottom) {
  int H = int(x.dim(2)), W = int(x.dim(3)), OH = H + top + bottom, OW = W + left + right;
  Tensor y = Tensor::empty({x.dim(0), x.dim(1), OH, OW});
  if (cpu_rows()) {
    long rows = long(x.dim(0) * x.dim(1)) * OH;
    size_t chunk = rows_per_item(rows, std::max(1L, long(OW) / 4));
    launch(Runtime::get().kernel("resample", "pad_reflect_rows"), {(size_t(rows) + chunk - 1) / chunk}, {1}, rows,
           int(chunk), x.mem(), H, W, left, top, OH, OW, y.mem());
  } else {
    long total = long(y.numel());
    auto [global, local, chunk] = elementwise_launch(total);
    launch(Runtime::get().kernel("resample", "pad_reflect"), {global}, {local}, total, chunk, x.mem(), H, W, left, top,
           OH, OW, y.mem());
  }
  return record(y, "pad_reflect", {x}, [=](const Tensor& g, const std::vector<bool>&) {
    return std::vector<Tensor>{pad_reflect_adjoint(g, left, right, top, bottom, H, W)};
  });
}

Tensor pad_reflect_adjoint(const Tensor& g, int left, int right, int top, int bottom, int H, int W) {
  int OH = int(g.dim(2)), OW = int(g.dim(3));
  Tensor gx = Tensor::empty({g.dim(0), g.dim(1), H, W});
  if (cpu_rows()) {
    long rows = long(g.dim(0) * g.dim(1)) * H;
    size_t chunk = rows_per_item(rows, std::max(1L, long(OW) / 2));
    launch(Runtime::get().kernel("resample", "pad_reflect_adjoint_rows"), {(size_t(rows) + chunk - 1) / chunk}, {1},
           rows, int(chunk), g.mem(), H, W, left, top, OH, OW, gx.mem());
  } else {
    long total = long(gx.numel());
    auto [global, local, chunk] = elementwise_launch(total);
    launch(Runtime::get().kernel("resample", "pad_reflect_adjoint"), {global}, {local}, total, chunk, g.mem(), H, W,
           left, top, OH, OW, gx.mem());
  }
  return record(gx, "pad_reflect_adjoint", {g}, [=](const Tensor& gg, const std::vector<bool>&) {
    return std::vector<Tensor>{pad_reflect_impl(gg, left, right, top, bottom)};
  });
}

Tensor bilinear_adjoint(const Tensor& g);

Tensor bilinear_impl(const Tensor& x) {
  check4(x, "upsample_bilinear2x");
  int H = int(x.dim(2)), W = int(x.dim(3));
  Tensor y = Tensor::empty({x.dim(0), x.dim(1), 2 * H, 2 * W});
  if (cpu_rows()) {
    long rows = long(x.dim(0) * x.dim(1)) * 2 * H;
    size_t chunk = rows_per_item(rows, 8L * W);
    launch(Runtime::get().kernel("resample", "bilinear2x_rows"), {(size_t(rows) + chunk - 1) / chunk}, {1}, rows,
           int(chunk), x.mem(), H, W, y.mem());
  } else {
    long total = long(y.numel());
    auto [global, local, chunk] = elementwise_launch(total);
    launch(Runtime::get().kernel("resample", "bilinear2x"), {global}, {local}, total, chunk, x.mem(), H, W, y.mem());
  }
  return record(y, "upsample_bilinear2x", {x}, [](const Tensor& g, const std::vector<bool>&) {
    return std::vector<Tensor>{bilinear_adjoint(g)};
  });
}

Tensor bilinear_adjoint(const Tensor& g) {
  int H = int(g.dim(2)) / 2, W = int(g.dim(3)) / 2;
  Tensor gx = Tensor::empty({g.dim(0), g.dim(1), H, W});
  if (cpu_rows()) {
    long rows = long(g.dim(0) * g.dim(1)) * H;
    size_t chunk = rows_per_item(rows, 16L * W);
    launch(Runtime::get().kernel("resample", "bilinear2x_adjoint_rows"), {(size_t(rows) + chunk - 1) / chunk}, {1},
           rows, int(chunk), g.mem(), H, W, gx.mem());
  } else {
    long total = long(gx.numel());
    auto [global, local, chunk] = elementwise_launch(total);
    launch(Runtime::get().kernel("resample", "bilinear2x_adjoint"), {global}, {local}, total, chunk, g.mem(), H, W,
           gx.mem());
  }
  return record(gx, "upsample_bilinear2x_adjoint", {g}, [](const Tensor& gg, const std::vector<bool>&) {
    return std::vector<Tensor>{bilinear_impl(gg)};
  });
}

// (outer, mid, inner) view for dim 0 or 1
void split(const Shape& s, int dim, long& outer, long& mid, long& inner) {
  if (dim != 0 && dim != 1) throw std::invalid_argument("concat/narrow support dim 0 (N) or 1 (C)");
  outer = dim == 0 ? 1 : long(s[0]);
  mid = long(s[size_t(dim)]);
  inner = 1;
  for (size_t i = size_t(dim) + 1; i < s.size(); ++i) inner *= long(s[i]);
}

// outer runs of len*inner floats, src run o at (o*s_mid + s_off)*inner, dst run o at
// (o*d_mid + d_off)*inner: one rectangular buffer copy (the driver's memcpy per run; a kernel
// with a div/mod per element ran at a sixth of copy speed on PoCL).
void copy_block(const Tensor& src, long s_mid, long s_off, const Tensor& dst, long d_mid, long d_off, long outer,
                long len, long inner) {
  if (outer <= 0 || len <= 0 || inner <= 0) return;
  auto [global, local, chunk] = detail::elementwise_launch(outer * len * inner);
  launch(Runtime::get().kernel("elementwise", "copy_rows"), {global}, {local}, outer, len * inner, chunk, src.mem(),
         s_off * inner, s_mid * inner, dst.mem(), d_off * inner, d_mid * inner);
}

Tensor narrow_adjoint(const Tensor& g, int dim, int64_t start, const Shape& full);
}  // namespace

Tensor upfirdn2d(const Tensor& x, const std::vector<float>& k, int kh, int kw, int up, int down, int padx0, int padx1,
                 int pady0, int pady1) {
  if (int(k.size()) != kh * kw) throw std::invalid_argument("upfirdn2d: kernel size mismatch");
  if (up < 1 || down < 1) throw std::invalid_argument("upfirdn2d: up and down must be >= 1");
  const Tensor& kdev = taps_on_device(k);
  return upfirdn2d_impl(x, kdev, k, kh, kw, false, up, down, padx0, padx1, pady0, pady1);
}

Tensor pad_reflect(const Tensor& x, int left, int right, int top, int bottom) {
  check4(x, "pad_reflect");
  if (left < 0 || right < 0 || top < 0 || bottom < 0 || std::max(left, right) >= x.dim(3) ||
      std::max(top, bottom) >= x.dim(2))
    throw std::invalid_argument("pad_reflect: padding must be smaller than the input " + shape_str(x.shape()));
  return pad_reflect_impl(x, left, right, top, bottom);
}

Tensor upsample_bilinear2x(const Tensor& x) { return bilinear_impl(x); }

Tensor concat(const std::vector<Tensor>& xs, int dim) {
  if (xs.empty()) throw std::invalid_argument("concat of nothing");
  Shape s = xs[0].shape();
  int64_t total_mid = 0;
  for (auto& x : xs) {
    Shape t = x.shape();
    if (t.size() != s.size()) throw std::invalid_argument("concat: ranks differ");
    for (size_t i = 0; i < s.size(); ++i)
      if (int(i) != dim && t[i] != s[i])
        throw std::invalid_argument("concat: shapes " + shape_str(s) + " and " + shape_str(t) + " differ off dim " +
                                    std::to_string(dim));
    total_mid += t[size_t(dim)];
  }
  s[size_t(dim)] = total_mid;
  Tensor y = Tensor::empty(s);
  long outer, mid, inner;
  split(s, dim, outer, mid, inner);
  long off = 0;
  std::vector<int64_t> starts;
  for (auto& x : xs) {
    long len = long(x.dim(dim));
    copy_block(x, len, 0, y, mid, off, outer, len, inner);
    starts.push_back(off);
    off += len;
  }
  std::vector<int64_t> lens;
  for (auto& x : xs) lens.push_back(x.dim(dim));
  return record(y, "concat", xs, [dim, starts, lens](const Tensor& g, const std::vector<bool>& need) {
    std::vector<Tensor> out;
    for (size_t i = 0; i < starts.size(); ++i) out.push_back(need[i] ? narrow(g, dim, starts[i], lens[i]) : Tensor());
    return out;
  });
}

Tensor narrow(const Tensor& x, int dim, int64_t start, int64_t length) {
  Shape s = x.shape();
  if (start < 0 || length < 0 || start + length > s[size_t(dim)])
    throw std::invalid_argument("narrow: [" + std::to_string(start) + ", +" + std::to_string(length) + ") out of " +
                                shape_str(s));
  long outer, mid, inner;
  split(s, dim, outer, mid, inner);
  Shape o = s;
  o[size_t(dim)] = length;
  Tensor y = Tensor::empty(o);
  copy_block(x, mid, long(start), y, long(length), 0, outer, long(length), inner);
  return record(y, "narrow", {x}, [dim, start, s](const Tensor& g, const std::vector<bool>&) {
    return std::vector<Tensor>{narrow_adjoint(g, dim, start, s)};
  });
}

namespace {
Tensor narrow_adjoint(const Tensor& g, int dim, int64_t start, const Shape& full) {
  Tensor y = Tensor::zeros(full);
  long outer, mid, inner;
  split(full, dim, outer, mid, inner);
  long len = long(g.dim(dim));
  copy_block(g, len, 0, y, mid, long(start), outer, len, inner);
  return record(y, "narrow_adjoint", {g}, [dim, start, len](const Tensor& gg, const std::vector<bool>&) {
    return std::vector<Tensor>{narrow(gg, dim, start, len)};
  });
}
}  // namespace

Tensor flip_w(const Tensor& x) {
  Tensor y = Tensor::empty(x.shape());
  long total = long(x.numel());
  auto [global, local, chunk] = elementwise_launch(total);
  launch(Runtime::get().kernel("resample", "flip_w"), {global}, {local}, total, chunk, x.mem(), int(x.dim(-1)), y.mem());
  return record(y, "flip_w", {x}, [](const Tensor& g, const std::vector<bool>&) {
    return std::vector<Tensor>{flip_w(g)};
  });
}

Tensor swap_pairs(const Tensor& x) {
  if (x.dim(0) % 2) throw std::invalid_argument("swap_pairs needs an even batch, got " + shape_str(x.shape()));
  Tensor y = Tensor::empty(x.shape());
  long total = long(y.numel());
  auto [global, local, chunk] = elementwise_launch(total);
  launch(Runtime::get().kernel("resample", "swap_pairs"), {global}, {local}, total, chunk, x.mem(),
         long(x.numel() / x.dim(0)), y.mem());
  return record(y, "swap_pairs", {x}, [](const Tensor& g, const std::vector<bool>&) {
    return std::vector<Tensor>{swap_pairs(g)};
  });
}

Tensor transpose01(const Tensor& x) {
  if (x.rank() < 2) throw std::invalid_argument("transpose01 needs rank >= 2, got " + shape_str(x.shape()));
  Shape o = x.shape();
  std::swap(o[0], o[1]);
  int A = int(x.dim(0)), B = int(x.dim(1)), R = int(x.numel() / std::max<int64_t>(1, x.dim(0) * x.dim(1)));
  Tensor y = Tensor::empty(o);
  long total = long(y.numel());
  auto [global, local, chunk] = elementwise_launch(total);
  launch(Runtime::get().kernel("resample", "transpose01"), {global}, {local}, total, chunk, x.mem(), A, B, R, y.mem());
  return record(y, "transpose01", {x}, [](const Tensor& g, const std::vector<bool>&) {
    return std::vector<Tensor>{transpose01(g)};
  });
}

}  // namespace semm::ops
