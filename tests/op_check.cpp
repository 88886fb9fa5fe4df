#include "op_check.h"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace semm::test {

namespace {
using ref::T;

double max_abs(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m = std::max(m, std::fabs(x));
  return m;
}

// Normalised error: 1.0 means exactly at the tolerance rtol * max|ref| + atol.
double norm_err(const std::vector<float>& got, const std::vector<double>& want, double rtol, double atol,
                size_t* worst = nullptr) {
  REQUIRE(got.size() == want.size());
  double scale = rtol * max_abs(want) + atol, e = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    double d = std::fabs(double(got[i]) - want[i]) / scale;
    if (!(d <= e)) {  // also catches NaN
      e = std::isnan(d) ? 1e30 : d;
      if (worst) *worst = i;
    }
  }
  return e;
}

double dot(const T& a, const std::vector<double>& r) {
  double s = 0;
  for (size_t i = 0; i < a.v.size(); ++i) s += a.v[i] * r[i];
  return s;
}

std::vector<size_t> sample(size_t n, size_t k, std::mt19937& rng) {
  std::vector<size_t> idx(n);
  for (size_t i = 0; i < n; ++i) idx[i] = i;
  if (n > k) {
    std::shuffle(idx.begin(), idx.end(), rng);
    idx.resize(k);
  }
  return idx;
}
}  // namespace

CheckResult check_op(const OpCase& c, unsigned seed) {
  INFO("op case: " << c.name);
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd(0.0, 1.0);
  const size_t n_in = c.inputs.size();
  std::vector<T> rin(n_in);
  std::vector<bool> diff(n_in, true);
  for (int i : c.no_grad_inputs) diff[size_t(i)] = false;
  for (size_t i = 0; i < n_in; ++i) {
    Gen g = i < c.gen.size() ? c.gen[i] : Gen::Normal;
    rin[i].shape = c.inputs[i];
    for (int64_t j = 0; j < ref::prod(c.inputs[i]); ++j) {
      double u = nd(rng);
      if (g == Gen::Positive) u = 0.5 + std::fabs(u);
      if (g == Gen::AwayFromZero) u = (u < 0 ? -1 : 1) * (0.25 + std::fabs(u));
      rin[i].v.push_back(double(float(u)));  // host and device see the same values
    }
  }
  auto to_dev = [&](bool grad) {
    std::vector<Tensor> d;
    for (size_t i = 0; i < n_in; ++i) {
      std::vector<float> f(rin[i].v.begin(), rin[i].v.end());
      d.push_back(Tensor::from_host(f, rin[i].shape, grad && diff[i]));
    }
    return d;
  };
  CheckResult res;

  // forward
  std::vector<Tensor> din = to_dev(true);
  Tensor out = c.dev(din);
  T want = c.ref(rin);
  REQUIRE(out.shape() == want.shape);
  res.fwd_err = norm_err(out.to_host(), want.v, 1e-4, 1e-5);
  CHECK_MESSAGE(res.fwd_err <= 1.0, c.name << " forward error " << res.fwd_err << " x tolerance");

  // first derivatives: L = <out, r>
  std::vector<double> r;
  for (size_t j = 0; j < want.v.size(); ++j) r.push_back(double(float(nd(rng))));
  std::vector<float> rf(r.begin(), r.end());
  Tensor rdev = Tensor::from_host(rf, want.shape);
  bool any_diff = false;
  for (size_t i = 0; i < n_in; ++i) any_diff = any_diff || diff[i];
  if (any_diff) {
    backward(out, rdev);
    const double h = 1e-3;
    for (size_t i = 0; i < n_in; ++i) {
      if (!diff[i]) continue;
      REQUIRE_MESSAGE(din[i].grad().defined(), c.name << ": no gradient for input " << i);
      std::vector<float> g = din[i].grad().to_host();
      std::vector<double> fd(g.size(), 0.0);
      std::vector<float> gs;
      std::vector<double> fds;
      for (size_t j : sample(g.size(), 400, rng)) {
        std::vector<T> p = rin, m = rin;
        p[i].v[j] += h;
        m[i].v[j] -= h;
        fds.push_back((dot(c.ref(p), r) - dot(c.ref(m), r)) / (2 * h));
        gs.push_back(g[j]);
      }
      double e = norm_err(gs, fds, 2e-4, 1e-5);
      res.grad_err = std::max(res.grad_err, e);
      CHECK_MESSAGE(e <= 1.0, c.name << " gradient of input " << i << " error " << e << " x tolerance");
    }
  }

  // second derivatives: P = sum((dL/dx)^2), differentiated w.r.t. input w through the tape
  if (c.second_order) {
    const size_t xi = size_t(c.so_x), wi = size_t(c.so_w < 0 ? c.so_x : c.so_w);
    std::vector<Tensor> d2 = to_dev(true);
    Tensor L = ops::sum_all(ops::mul(c.dev(d2), rdev));
    Tensor gx = grad({L}, {d2[xi]}, {}, true)[0];
    Tensor P = ops::sum_all(ops::square(gx));
    Tensor gw = grad({P}, {d2[wi]})[0];
    std::vector<float> got = gw.to_host();
    auto penalty = [&](const std::vector<T>& in) {
      const double h1 = 1e-3;  // roundoff, not truncation, is what the outer difference amplifies
      double s = 0;
      for (size_t j = 0; j < in[xi].v.size(); ++j) {
        std::vector<T> p = in, m = in;
        p[xi].v[j] += h1;
        m[xi].v[j] -= h1;
        double d = (dot(c.ref(p), r) - dot(c.ref(m), r)) / (2 * h1);
        s += d * d;
      }
      return s;
    };
    const double h2 = 1e-3;
    std::vector<float> gs;
    std::vector<double> fds;
    for (size_t j : sample(got.size(), 24, rng)) {
      std::vector<T> p = rin, m = rin;
      p[wi].v[j] += h2;
      m[wi].v[j] -= h2;
      fds.push_back((penalty(p) - penalty(m)) / (2 * h2));
      gs.push_back(got[j]);
    }
    res.so_err = norm_err(gs, fds, 5e-4, 1e-5);
    CHECK_MESSAGE(res.so_err <= 1.0, c.name << " second derivative error " << res.so_err << " x tolerance");
  }
  std::printf("  %-34s fwd %.3f  grad %.3f  2nd %.3f  (x tolerance)\n", c.name.c_str(), res.fwd_err, res.grad_err,
              res.so_err);
  return res;
}

}  // namespace semm::test
