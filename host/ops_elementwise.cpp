// Elementwise ops, broadcasting, reductions, activations.
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "host/ops.h"

namespace semm::ops {

namespace {
enum Unary { U_AFFINE = 0, U_CLAMP, U_SQRT, U_RSQRT, U_SQUARE, U_ABS, U_SOFTPLUS, U_SIGMOID, U_SIGN, U_INRANGE, U_EXP,
             U_LOG, U_FILL };
enum Binary { B_ADD = 0, B_SUB, B_MUL, B_DIV, B_LRELU_GRAD, B_AXPBY };

// (N, C, S) view of a rank-1..4 shape: trailing axes padded with 1, S = d2 * d3.
struct NCS {
  int64_t n, c, s;
};
NCS ncs(const Shape& sh) {
  int64_t d[4] = {1, 1, 1, 1};
  for (size_t i = 0; i < sh.size(); ++i) d[i] = sh[i];
  return {d[0], d[1], d[2] * d[3]};
}

// Output shape of a broadcast; each operand axis must equal the output's or be 1, and the
// spatial axes (2, 3) broadcast together.
Shape broadcast_shape(const Shape& a, const Shape& b, const char* op) {
  if (a.size() != b.size())
    throw std::invalid_argument(std::string(op) + ": ranks differ: " + shape_str(a) + " vs " + shape_str(b));
  Shape out(a.size());
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i] != b[i] && a[i] != 1 && b[i] != 1)
      throw std::invalid_argument(std::string(op) + ": shapes do not broadcast: " + shape_str(a) + " vs " + shape_str(b));
    out[i] = std::max(a[i], b[i]);
  }
  auto check_spatial = [&](const Shape& s) {
    if (s.size() == 4 && !((s[2] == out[2] && s[3] == out[3]) || (s[2] == 1 && s[3] == 1)))
      throw std::invalid_argument(std::string(op) + ": H and W must broadcast together: " + shape_str(s) + " vs " +
                                  shape_str(out));
    if (s.size() == 3 && s[2] != out[2] && s[2] != 1) throw std::invalid_argument(op);
  };
  check_spatial(a);
  check_spatial(b);
  return out;
}

// True when `out` shares no buffer with the inputs (a fresh output, not an in-place update).
static bool fresh_output(const Tensor& out, std::initializer_list<Tensor> inputs) {
  for (const Tensor& t : inputs)
    if (t.defined() && t.mem() == out.mem()) return false;
  return true;
}

// Planes per work-item of the plane-wise CPU kernels: about 64K floats each, at least 8 work-items
// where there are planes enough.
static long plane_chunk(long planes, long plane_size) {
  return std::max<long>(1, std::min<long>(std::max<long>(1, planes / 8), (65536 + plane_size - 1) / plane_size));
}

void binary_raw(int op, const Tensor& a, const Tensor& b, const Tensor& out, float p0 = 0, float p1 = 0) {
  NCS o = ncs(out.shape()), x = ncs(a.shape()), y = ncs(b.shape());
  auto strides = [&](NCS v) {
    long sS = v.s == o.s ? 1 : 0;
    long sC = v.c == o.c ? long(v.s) : 0;
    long sN = v.n == o.n ? long(v.c * v.s) : 0;
    return std::make_tuple(sN, sC, sS);
  };
  auto [xn, xc, xs] = strides(x);
  auto [yn, yc, ys] = strides(y);
  long n = long(out.numel());
  auto& rt = Runtime::get();
  rt.set_profile_tag([&] { return "op" + std::to_string(op) + " n" + std::to_string(n); });
  // streaming stores for fresh outputs only (an in-place sum rewrites lines it has just read)
  const int nt = int(fresh_output(out, {a, b}) && rt.stream_stores(size_t(n) * 4));
  if (rt.flavor() == KernelFlavor::Cpu && o.s >= 64) {
    // whole planes per work-item: contiguous, vectorisable inner loops
    long planes = long(o.n * o.c);
    long chunk = plane_chunk(planes, o.s);
    launch(rt.kernel("elementwise", "binary_planes"), {size_t((planes + chunk - 1) / chunk)}, {1}, op, planes,
           int(chunk), int(o.c), int(o.s), a.mem(), xn, xc, int(xs), b.mem(), yn, yc, int(ys), out.mem(), p0, p1, nt);
    return;
  }
  if (rt.flavor() == KernelFlavor::Cpu && o.s == 1 && o.c >= 64) {
    // (N, C) matrices: rows of C contiguous values are the planes
    long planes = long(o.n);
    long chunk = plane_chunk(planes, o.c);
    long xr = x.n == o.n ? long(x.c) : 0, yr = y.n == o.n ? long(y.c) : 0;
    launch(rt.kernel("elementwise", "binary_planes"), {size_t((planes + chunk - 1) / chunk)}, {1}, op, planes,
           int(chunk), 1, int(o.c), a.mem(), xr, 0L, int(x.c == o.c), b.mem(), yr, 0L, int(y.c == o.c), out.mem(), p0,
           p1, nt);
    return;
  }
  auto [global, local, chunk] = detail::elementwise_launch(n);
  cl_kernel k = Runtime::get().kernel("elementwise", "binary");
  launch(k, {global}, {local}, op, n, chunk, int(o.c), int(o.s), a.mem(), xn, xc, xs, b.mem(), yn, yc, ys, out.mem(),
         p0, p1);
}

Tensor binary_new(int op, const Tensor& a, const Tensor& b, const char* name) {
  Tensor out = Tensor::empty(broadcast_shape(a.shape(), b.shape(), name));
  binary_raw(op, a, b, out);
  return out;
}

Tensor neg(const Tensor& x) { return scale(x, -1.f); }
}  // namespace

namespace detail {
std::tuple<size_t, size_t, int> elementwise_launch(long n) {
  if (Runtime::get().flavor() == KernelFlavor::Gpu) return {round_up(size_t(std::max(n, 1L)), 256), 256, 1};
  long chunk = std::max<long>(4096, (n + 63) / 64);
  return {size_t((n + chunk - 1) / chunk), 1, int(chunk)};
}
void unary_raw(int op, const Tensor& x, const Tensor& y, float a, float b) {
  long n = long(y.numel());
  Runtime::get().set_profile_tag([&] { return "op" + std::to_string(op) + " n" + std::to_string(n); });
  auto [global, local, chunk] = elementwise_launch(n);
  const int nt = int(fresh_output(y, {x}) && Runtime::get().stream_stores(size_t(n) * 4));
  launch(Runtime::get().kernel("elementwise", "unary"), {global}, {local}, op, n, chunk, x.mem(), y.mem(), a, b, nt);
}
Tensor unary_new(int op, const Tensor& x, float a, float b) {
  Tensor y = Tensor::empty(x.shape());
  unary_raw(op, x, y, a, b);
  return y;
}
void fill_raw(const Tensor& y, float v) { unary_raw(U_FILL, y, y, v, 0.f); }
void add_into(const Tensor& a, const Tensor& b) {
  if (a.shape() != b.shape()) throw std::invalid_argument("add_into: " + shape_str(a.shape()) + " += " + shape_str(b.shape()));
  binary_raw(B_ADD, a, b, a);  // (each element read, then written by the same work-item)
}
}  // namespace detail

using detail::unary_new;

Tensor lincomb(const Tensor& a, const Tensor& b, float alpha, float beta) {
  Tensor out = Tensor::empty(broadcast_shape(a.shape(), b.shape(), "lincomb"));
  binary_raw(B_AXPBY, a, b, out, alpha, beta);
  Shape sa = a.shape(), sb = b.shape();
  return record(out, "lincomb", {a, b}, [sa, sb, alpha, beta](const Tensor& g, const std::vector<bool>& need) {
    Tensor ga = need[0] || alpha == beta ? scale(g, alpha) : Tensor();
    Tensor gb = alpha == beta ? ga : need[1] ? scale(g, beta) : Tensor();
    return std::vector<Tensor>{need[0] ? sum_to(ga, sa) : Tensor(), need[1] ? sum_to(gb, sb) : Tensor()};
  });
}

Tensor add(const Tensor& a, const Tensor& b) {
  Tensor out = binary_new(B_ADD, a, b, "add");
  Shape sa = a.shape(), sb = b.shape();
  return record(out, "add", {a, b}, [sa, sb](const Tensor& g, const std::vector<bool>& need) {
    return std::vector<Tensor>{need[0] ? sum_to(g, sa) : Tensor(), need[1] ? sum_to(g, sb) : Tensor()};
  });
}

Tensor sub(const Tensor& a, const Tensor& b) {
  Tensor out = binary_new(B_SUB, a, b, "sub");
  Shape sa = a.shape(), sb = b.shape();
  return record(out, "sub", {a, b}, [sa, sb](const Tensor& g, const std::vector<bool>& need) {
    return std::vector<Tensor>{need[0] ? sum_to(g, sa) : Tensor(), need[1] ? sum_to(neg(g), sb) : Tensor()};
  });
}

namespace {
// (N, C, 1...) sums over each plane of a * b, a and b of one (N, C, S...) shape, in one pass (CPU
// flavour), recorded with its own gradients (the per-plane sums broadcast back, times the other).
Tensor plane_dots(const Tensor& a, const Tensor& b) {
  NCS v = ncs(a.shape());
  Shape ps_shape(a.shape().size(), 1);
  ps_shape[0] = a.shape()[0], ps_shape[1] = a.shape()[1];
  Tensor ps = Tensor::empty(ps_shape);
  const long planes = long(v.n * v.c), chunk = plane_chunk(planes, v.s);
  launch(Runtime::get().kernel("reduce", "mul_plane_sums"), {size_t((planes + chunk - 1) / chunk)}, {1}, planes,
         int(chunk), int(v.s), a.mem(), b.mem(), ps.mem());
  return record(ps, "plane_dots", {a, b}, [a, b](const Tensor& u, const std::vector<bool>& need) {
    return std::vector<Tensor>{need[0] ? mul(b, u) : Tensor(), need[1] ? mul(a, u) : Tensor()};
  });
}
// The gradient of a factor of a product: sum_to(g * other, target). Where the factor is one value
// per plane (modulation, per-channel scales) of a full product, the sums come from one pass
// instead of a product tensor and a reduction over it (paper-config training iteration, serialised
// profile: binary_planes + reduce_sum_runs 971 -> 845 ms, plus 45 ms of mul_plane_sums).
Tensor factor_grad(const Tensor& g, const Tensor& other, const Shape& target) {
  const Shape& gs = g.shape();
  const bool per_plane = Runtime::get().flavor() == KernelFlavor::Cpu && other.shape() == gs &&
                         target.size() == gs.size() && gs.size() >= 3 && ncs(gs).s >= 64 && ncs(target).s == 1 &&
                         (target[0] == 1 || target[0] == gs[0]) && (target[1] == 1 || target[1] == gs[1]);
  return sum_to(per_plane ? plane_dots(g, other) : mul(g, other), target);
}
}  // namespace

Tensor mul(const Tensor& a, const Tensor& b) {
  Tensor out = binary_new(B_MUL, a, b, "mul");
  return record(out, "mul", {a, b}, [a, b](const Tensor& g, const std::vector<bool>& need) {
    return std::vector<Tensor>{need[0] ? factor_grad(g, b, a.shape()) : Tensor(),
                               need[1] ? factor_grad(g, a, b.shape()) : Tensor()};
  });
}

Tensor div(const Tensor& a, const Tensor& b) {
  Tensor out = binary_new(B_DIV, a, b, "div");
  return record(out, "div", {a, b}, [a, b](const Tensor& g, const std::vector<bool>& need) {
    return std::vector<Tensor>{need[0] ? sum_to(div(g, b), a.shape()) : Tensor(),
                               need[1] ? sum_to(neg(div(mul(g, a), mul(b, b))), b.shape()) : Tensor()};
  });
}

Tensor affine(const Tensor& x, float a, float b) {
  Tensor y = unary_new(U_AFFINE, x, a, b);
  return record(y, "affine", {x}, [a](const Tensor& g, const std::vector<bool>&) {
    return std::vector<Tensor>{scale(g, a)};
  });
}
Tensor scale(const Tensor& x, float s) { return affine(x, s, 0.f); }
Tensor add_scalar(const Tensor& x, float s) { return affine(x, 1.f, s); }

Tensor clamp(const Tensor& x, float lo, float hi) {
  Tensor y = unary_new(U_CLAMP, x, lo, hi);
  return record(y, "clamp", {x}, [x, lo, hi](const Tensor& g, const std::vector<bool>&) {
    return std::vector<Tensor>{mul(g, unary_new(U_INRANGE, x.detach(), lo, hi))};
  });
}

Tensor sqrt(const Tensor& x) {
  Tensor y = unary_new(U_SQRT, x, 0, 0);
  return record(y, "sqrt", {x}, [x](const Tensor& g, const std::vector<bool>&) {
    return std::vector<Tensor>{mul(g, scale(rsqrt(x), 0.5f))};
  });
}

Tensor rsqrt(const Tensor& x) {
  Tensor y = unary_new(U_RSQRT, x, 0, 0);
  return record(y, "rsqrt", {x}, [x](const Tensor& g, const std::vector<bool>&) {
    Tensor r = rsqrt(x);
    return std::vector<Tensor>{mul(g, scale(mul(r, square(r)), -0.5f))};
  });
}

Tensor square(const Tensor& x) {
  Tensor y = unary_new(U_SQUARE, x, 0, 0);
  return record(y, "square", {x}, [x](const Tensor& g, const std::vector<bool>&) {
    return std::vector<Tensor>{mul(g, scale(x, 2.f))};
  });
}

Tensor abs(const Tensor& x) {
  Tensor y = unary_new(U_ABS, x, 0, 0);
  return record(y, "abs", {x}, [x](const Tensor& g, const std::vector<bool>&) {
    return std::vector<Tensor>{mul(g, unary_new(U_SIGN, x.detach(), 0, 0))};
  });
}

Tensor softplus(const Tensor& x) {
  Tensor y = unary_new(U_SOFTPLUS, x, 0, 0);
  return record(y, "softplus", {x}, [x](const Tensor& g, const std::vector<bool>&) {
    return std::vector<Tensor>{mul(g, sigmoid(x))};
  });
}

Tensor sigmoid(const Tensor& x) {
  Tensor y = unary_new(U_SIGMOID, x, 0, 0);
  return record(y, "sigmoid", {x}, [x](const Tensor& g, const std::vector<bool>&) {
    Tensor s = sigmoid(x);
    return std::vector<Tensor>{mul(g, mul(s, affine(s, -1.f, 1.f)))};
  });
}

Tensor exp(const Tensor& x) {
  Tensor y = unary_new(U_EXP, x, 0, 0);
  return record(y, "exp", {x}, [x](const Tensor& g, const std::vector<bool>&) {
    return std::vector<Tensor>{mul(g, exp(x))};
  });
}

Tensor log(const Tensor& x) {
  Tensor y = unary_new(U_LOG, x, 0, 0);
  return record(y, "log", {x}, [x](const Tensor& g, const std::vector<bool>&) {
    return std::vector<Tensor>{div(g, x)};
  });
}

// ---- reductions -----------------------------------------------------------------------------

// CPU flavour: 16 Kahan lanes per work-item along contiguous memory (runs of S when S is
// reduced, 16 neighbouring outputs otherwise); partial sums over P parts, then one run per output.
static void reduce_cpu(const NCS& i, const NCS& o, int rn, int rc, int rs, cl_mem x, cl_mem out) {
  auto& rt = Runtime::get();
  const long O = long(o.n * o.c * o.s);
  const long pairs = long((rn ? i.n : 1) * (rc ? i.c : 1));
  long items, P, R;
  cl_kernel k;
  if (rs) {
    R = pairs * long(i.s);
    P = std::max<long>(1, std::min<long>(R / 4096, (64 + O - 1) / O));
    items = O;
    k = rt.kernel("reduce", "reduce_sum_runs");
  } else {
    R = pairs;
    items = (O / long(i.s)) * ((long(i.s) + 15) / 16);
    P = std::max<long>(1, std::min<long>(R / 256, (64 + items - 1) / items));
    k = rt.kernel("reduce", "reduce_sum_cols");
  }
  BufferPtr part = P > 1 ? rt.alloc(size_t(O * P) * sizeof(float)) : nullptr;
  launch(k, {size_t(items * P)}, {1}, P, R, int(i.n), int(i.c), int(i.s), rn, rc, int(o.c), x,
         P > 1 ? part->mem() : out);
  if (P > 1)  // out[o] = sum of the P partials of o: one run of P floats per output
    launch(rt.kernel("reduce", "reduce_sum_runs"), {size_t(O)}, {1}, 1L, P, 1, int(O), int(P), 0, 0, int(O),
           part->mem(), out);
}

static void reduce_raw(const Tensor& x, const Tensor& out) {
  NCS i = ncs(x.shape()), o = ncs(out.shape());
  int rn = o.n == 1 && i.n > 1, rc = o.c == 1 && i.c > 1, rs = o.s == 1 && i.s > 1;
  long R = long((rn ? i.n : 1) * (rc ? i.c : 1) * (rs ? i.s : 1));
  long O = long(out.numel());
  auto& rt = Runtime::get();
  // split long reductions over P partial sums so small outputs still use the whole device
  long want = rt.flavor() == KernelFlavor::Gpu ? 4096 : 64;
  long P = std::max<long>(1, std::min<long>(R / 2048, (want + O - 1) / O));
  if (rt.flavor() == KernelFlavor::Cpu && (rs || i.s >= 16)) {
    reduce_cpu(i, o, rn, rc, rs, x.mem(), out.mem());
    return;
  }
  cl_kernel k = rt.kernel("reduce", "reduce_sum");
  bool gpu = rt.flavor() == KernelFlavor::Gpu;
  size_t local = gpu ? 64 : 1;
  if (P == 1) {
    launch(k, {round_up(size_t(O), local)}, {local}, O, 1L, R, int(i.n), int(i.c), int(i.s), rn, rc, rs, int(o.c),
           int(o.s), x.mem(), out.mem());
    return;
  }
  Tensor part = Tensor::empty({O, P});
  launch(k, {round_up(size_t(O * P), local)}, {local}, O, P, R, int(i.n), int(i.c), int(i.s), rn, rc, rs, int(o.c),
         int(o.s), x.mem(), part.mem());
  launch(k, {round_up(size_t(O), local)}, {local}, O, 1L, P, int(O), int(P), 1, 0, 1, 0, 1, 1, part.mem(), out.mem());
}

// The backward rules of sum_to (broadcast back to the input's shape) and lrelu_backward (itself:
// linear in its gradient), shared by the ops that record results as those ops.
static BackwardFn sum_to_rule(const Shape& xs) {
  return [xs](const Tensor& g, const std::vector<bool>&) { return std::vector<Tensor>{broadcast_to(g, xs)}; };
}
static BackwardFn lrelu_backward_rule(const Tensor& y, float slope, float gain) {
  return [y, slope, gain](const Tensor& g, const std::vector<bool>&) {
    return std::vector<Tensor>{lrelu_backward(g, y, slope, gain)};
  };
}

Tensor sum_to(const Tensor& x, const Shape& shape) {
  if (x.shape() == shape) return x;
  Shape full = shape;
  if (full.size() < x.shape().size()) full.insert(full.begin(), x.shape().size() - full.size(), 1);
  if (full.size() != x.shape().size()) throw std::invalid_argument("sum_to: rank of " + shape_str(shape));
  broadcast_shape(full, x.shape(), "sum_to");
  for (size_t a = 0; a < full.size(); ++a)
    if (full[a] != 1 && full[a] != x.shape()[a])
      throw std::invalid_argument("sum_to: cannot reduce " + shape_str(x.shape()) + " to " + shape_str(shape));
  Tensor out = Tensor::empty(full);
  reduce_raw(x, out);
  Shape xs = x.shape();
  Tensor r = record(out, "sum_to", {x}, sum_to_rule(xs));
  return full == shape ? r : reshape(r, shape);
}

Tensor broadcast_to(const Tensor& x, const Shape& shape) {
  if (x.shape() == shape) return x;
  Tensor out = Tensor::empty(shape);
  Tensor zero = Tensor::zeros({1});
  Shape zs(shape.size(), 1);
  binary_raw(B_ADD, x, zero.reshape(zs), out);
  Shape xs = x.shape();
  return record(out, "broadcast_to", {x}, [xs](const Tensor& g, const std::vector<bool>&) {
    return std::vector<Tensor>{sum_to(g, xs)};
  });
}

Tensor sum(const Tensor& x, const std::vector<int>& axes, bool keepdim) {
  Shape keep = x.shape(), drop;
  std::vector<bool> red(x.shape().size(), false);
  for (int a : axes) red[size_t(a < 0 ? a + x.rank() : a)] = true;
  for (size_t a = 0; a < keep.size(); ++a) {
    if (red[a]) keep[a] = 1;
    else drop.push_back(keep[a]);
  }
  if (drop.empty()) drop = {1};
  Tensor s = sum_to(x, keep);
  return keepdim ? s : reshape(s, drop);
}

Tensor mean(const Tensor& x, const std::vector<int>& axes, bool keepdim) {
  int64_t n = 1;
  for (int a : axes) n *= x.dim(a);
  return scale(sum(x, axes, keepdim), 1.f / float(n));
}

Tensor sum_all(const Tensor& x) {
  Shape ones(x.shape().size(), 1);
  return reshape(sum_to(x, ones), {1});
}
Tensor mean_all(const Tensor& x) { return scale(sum_all(x), 1.f / float(x.numel())); }

// ---- activations ------------------------------------------------------------------------------

Tensor bias_lrelu(const Tensor& x, const Tensor& bias, float slope, float gain, const Tensor& noise) {
  NCS v = ncs(x.shape());
  if (bias.defined() && bias.numel() != v.c)
    throw std::invalid_argument("bias_lrelu: bias " + shape_str(bias.shape()) + " for input " + shape_str(x.shape()));
  if (noise.defined() && (noise.rank() != x.rank() || x.rank() < 3 || (noise.dim(0) != x.dim(0) && noise.dim(0) != 1) ||
                          noise.dim(1) != 1 || ncs(noise.shape()).s != v.s))
    throw std::invalid_argument("bias_lrelu: noise " + shape_str(noise.shape()) + " for input " + shape_str(x.shape()));
  const cl_mem nz = noise.defined() ? noise.mem() : x.mem();
  const long nsn = noise.defined() && noise.dim(0) == x.dim(0) ? long(v.s) : 0L;
  Tensor y = Tensor::empty(x.shape());
  long n = long(x.numel());
  auto& rt = Runtime::get();
  if (rt.flavor() == KernelFlavor::Cpu && v.s >= 64) {
    long planes = long(v.n * v.c);
    long chunk = plane_chunk(planes, v.s);
    launch(rt.kernel("elementwise", "bias_lrelu_planes"), {size_t((planes + chunk - 1) / chunk)}, {1}, planes,
           int(chunk), int(v.c), int(v.s), x.mem(), bias.defined() ? bias.mem() : x.mem(), int(bias.defined()), nz,
           int(noise.defined()), nsn, slope, gain, y.mem(), int(rt.stream_stores(size_t(n) * 4)));
  } else {
  auto [global, local, chunk] = detail::elementwise_launch(n);
  launch(Runtime::get().kernel("elementwise", "bias_lrelu"), {global}, {local}, n, chunk, int(v.c), int(v.s), x.mem(),
         bias.defined() ? bias.mem() : x.mem(), int(bias.defined()), nz, int(noise.defined()), nsn, slope, gain, y.mem());
  }
  Tensor yc = y.detach();
  Shape bshape = bias.defined() ? bias.shape() : Shape{}, nshape = noise.defined() ? noise.shape() : Shape{};
  Shape xshape = x.shape();
  return record(y, "bias_lrelu", {x, bias, noise},
                [yc, slope, gain, bshape, nshape, xshape](const Tensor& g, const std::vector<bool>& need) {
    Shape per_c(xshape.size(), 1);
    per_c[1] = xshape[1];
    Tensor gx, gb;
    if (need[1] && Runtime::get().flavor() == KernelFlavor::Cpu && ncs(xshape).s >= 64) {
      // the mask multiply and the per-plane sums of the bias gradient in one pass
      auto [gxp, ps] = lrelu_backward_plane_sums(g, yc, slope, gain);
      gx = gxp, gb = reshape(sum_to(ps, per_c), bshape);
    } else {
      gx = lrelu_backward(g, yc, slope, gain);
      if (need[1]) gb = reshape(sum_to(gx, per_c), bshape);
    }
    return std::vector<Tensor>{gx, gb, need[2] ? sum_to(gx, nshape) : Tensor()};
  });
}

// lrelu_backward(gy, y) of an (N, C, S...) tensor and its sums over each (n, c) plane, (N, C, 1...),
// in one pass (CPU flavour), each recorded as the op it stands for (lrelu_backward; sum_to)
std::pair<Tensor, Tensor> lrelu_backward_plane_sums(const Tensor& gy, const Tensor& y, float slope, float gain) {
  NCS v = ncs(gy.shape());
  Shape ps_shape(gy.shape().size(), 1);
  ps_shape[0] = gy.shape()[0], ps_shape[1] = gy.shape()[1];
  Tensor out = Tensor::empty(gy.shape()), ps = Tensor::empty(ps_shape);
  const long planes = long(v.n * v.c);
  const long chunk = plane_chunk(planes, v.s);
  launch(Runtime::get().kernel("reduce", "lrelu_grad_plane_sums"), {size_t((planes + chunk - 1) / chunk)}, {1}, planes,
         int(chunk), int(v.s), gy.mem(), y.mem(), gain, slope * gain, out.mem(), ps.mem(),
         int(Runtime::get().stream_stores(size_t(out.numel()) * 4)));
  out = record(out, "lrelu_backward", {gy}, lrelu_backward_rule(y, slope, gain));
  ps = record(ps, "sum_to", {out}, sum_to_rule(gy.shape()));
  return {out, ps};
}

Tensor lrelu_backward(const Tensor& gy, const Tensor& y, float slope, float gain) {
  Tensor out = Tensor::empty(gy.shape());
  binary_raw(B_LRELU_GRAD, gy, y, out, gain, slope * gain);
  return record(out, "lrelu_backward", {gy}, lrelu_backward_rule(y, slope, gain));
}

Tensor normalize_channels(const Tensor& x, float eps) {
  Shape per(x.shape());
  per[1] = 1;
  return mul(x, rsqrt(add_scalar(sum_to(square(x), per), eps)));
}

Tensor l1_loss(const Tensor& a, const Tensor& b) { return mean_all(abs(sub(a, b))); }

Tensor reshape(const Tensor& x, const Shape& shape) {
  if (numel_of(shape) != x.numel())
    throw std::invalid_argument("reshape " + shape_str(x.shape()) + " to " + shape_str(shape));
  if (shape == x.shape()) return x;
  auto impl = std::make_shared<TensorImpl>();
  impl->shape = shape;
  impl->buf = x.impl()->buf;
  Shape xs = x.shape();
  return record(Tensor(impl), "reshape", {x}, [xs](const Tensor& g, const std::vector<bool>&) {
    return std::vector<Tensor>{reshape(g, xs)};
  });
}

}  // namespace semm::ops
