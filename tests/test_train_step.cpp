// One training step against the original (../shared/golden/small/train_G, train_D): every loss
// term, the totals, the R1 penalty, every gradient and the parameters after one Adam step,
// within 1e-3 relative. Prints the worst term.
#include <doctest/doctest.h>

#include <cmath>
#include <algorithm>
#include <cstdio>
#include <map>

#include "host/optim.h"
#include "semm/fixture.h"
#include "semm/expressions.h"
#include "semm/losses.h"
#include "test_util.h"

using namespace semm;

namespace {
struct Worst {
  double e = 0;
  std::string name;
  // scale_floor: the magnitude below which the reference itself is not meaningful (see the
  // noise-strength gradients below); 0 for everything else.
  void check(const std::string& n, const std::vector<float>& got, const std::vector<float>& want, double rtol = 1e-3,
             double scale_floor = 0) {
    REQUIRE_MESSAGE(got.size() == want.size(), n);
    double m = scale_floor, d = 0;
    for (float w : want) m = std::max(m, double(std::fabs(w)));
    for (size_t i = 0; i < got.size(); ++i) {
      double x = std::fabs(double(got[i]) - want[i]);
      if (!(x <= d)) d = std::isnan(x) ? 1e30 : x;
    }
    double r = d / (rtol * m + 1e-7);
    CHECK_MESSAGE(r <= 1.0, n << ": " << r << " x tolerance (max |diff| " << d << ", max |golden| " << m << ")");
    if (r > e) e = r, name = n;
  }
};

TrainBatch fixture_batch(const Fixture& fx) {
  return {fx.tensor("batch/real"), fx.tensor("batch/real_swap"), fx.host("batch/label")};
}
}  // namespace

TEST_CASE("generator step: losses, gradients and Adam update equal the original's") {
  SEMM_REQUIRE_SHARED("train_G parity");
  std::string dir = semm::test::shared_dir() + "/golden/small";
  Fixture fx(dir);
  Model m = Model::from_fixture(dir, SemmConfig::small());
  // the fixture's fixed noise maps as leaves, so d total / d map is available too
  std::map<std::string, Tensor> maps;
  for (auto& n : nets::noise_modules(m.config())) maps[n] = fx.tensor("noise/" + n, true);
  m.set_noise_fn([&maps](const std::string& n, const Shape&) { return maps.at(n); });
  TrainBatch b = fixture_batch(fx);
  LossTerms lt = generator_losses(m, b, fx.host("train_G/random_age"));
  Worst w;
  for (auto& [n, t] : lt.terms) w.check("loss/" + n, t.to_host(), fx.host("train_G/loss/" + n));
  w.check("total", lt.total.to_host(), fx.host("train_G/total"));
  std::vector<Tensor> params;
  std::vector<std::string> names;
  for (const char* net : {"E", "G", "TExp", "TAge"})
    for (auto& s : param_specs(m.config()))
      if (s.name.rfind(std::string(net) + ".", 0) == 0) params.push_back(m.params().at(s.name)), names.push_back(s.name);
  std::vector<Tensor> wanted = params;
  for (auto& [n, t] : maps) wanted.push_back(t);
  auto all = grad({lt.total}, wanted);
  std::vector<Tensor> grads(all.begin(), all.begin() + long(params.size()));
  // A noise strength's gradient is sum_{b,c,h,w} g * n: at 256^2 that sum cancels ~1000-fold
  // (sum |g n| = 12 against a value of 0.0098), so the float32 reference carries an absolute error
  // of order 1e-6 * sum |g n|. For these scalars the relative tolerance applies to
  // max(|golden|, sum |g n| / 100); the same gradient recomputed through d total / d map must
  // agree with ours to 1e-5 of sum |g n| (an independent path through the tape).
  std::map<std::string, double> floor;
  size_t k = params.size();
  for (auto& [n, t] : maps) {
    auto gm = all[k++].to_host(), nv = t.to_host();
    float wn = m.params().at(n + ".weight").to_host()[0];
    double s = 0, sa = 0;
    for (size_t i = 0; i < gm.size(); ++i) s += double(nv[i]) * gm[i] / wn, sa += std::fabs(double(nv[i]) * gm[i] / wn);
    floor[n + ".weight"] = sa / 100;
    double ours = grads[size_t(std::find(names.begin(), names.end(), n + ".weight") - names.begin())].to_host()[0];
    CHECK_MESSAGE(std::fabs(ours - s) <= 1e-5 * sa, n << ": weight gradient " << ours << " vs via the map " << s);
  }
  for (size_t i = 0; i < params.size(); ++i)
    w.check("grad/" + names[i], grads[i].to_host(), fx.host("train_G/grad/" + names[i]), 1e-3,
            floor.count(names[i]) ? floor[names[i]] : 0.0);
  // the trainer's branch-by-branch gradients (one branch's graph alive at a time) match as well
  std::vector<Tensor> gb;
  generator_gradients(m, b, fx.host("train_G/random_age"), params, gb);
  REQUIRE(gb.size() == params.size());
  for (size_t i = 0; i < params.size(); ++i)
    w.check("branchwise grad/" + names[i], gb[i].to_host(), fx.host("train_G/grad/" + names[i]), 1e-3,
            floor.count(names[i]) ? floor[names[i]] : 0.0);
  // one Adam step from zero state (the original's optimizer_G: E + G + TExp; T_age frozen)
  Adam opt;
  std::vector<Tensor> group;
  for (size_t i = 0; i < params.size(); ++i)
    if (names[i].rfind("TAge.", 0) != 0) params[i].set_grad(grads[i]), group.push_back(params[i]);
  opt.add_group(group, 0.002f, 0.f, 0.99f, 1e-8f);
  opt.step();
  int compared = 0;
  for (auto& n : fx.names("train_G/adam_after/")) {
    std::string key = n.substr(19);
    w.check("adam_after/" + key, m.params().at(key).to_host(), fx.host(n));
    ++compared;
  }
  CHECK(compared > 0);
  std::printf("generator step: %zu loss terms, %zu gradients, %d Adam results; worst %s at %.3f x tolerance\n",
              lt.terms.size(), params.size(), compared, w.name.c_str(), w.e);
}

TEST_CASE("discriminator step and exact lazy R1 equal the original's") {
  SEMM_REQUIRE_SHARED("train_D parity");
  std::string dir = semm::test::shared_dir() + "/golden/small";
  Fixture fx(dir);
  Model m = Model::from_fixture(dir, SemmConfig::small());
  TrainBatch b = fixture_batch(fx);
  LossTerms lt = discriminator_losses(m, b, fx.host("train_D/random_age"));
  Worst w;
  for (auto& [n, t] : lt.terms) w.check("loss/" + n, t.to_host(), fx.host("train_D/loss/" + n));
  w.check("total", lt.total.to_host(), fx.host("train_D/total"));
  std::vector<Tensor> dp = m.parameters("D");
  std::vector<std::string> names;
  for (auto& s : param_specs(m.config()))
    if (s.name[0] == 'D') names.push_back(s.name);
  auto gd = grad({lt.total}, dp);
  for (size_t i = 0; i < dp.size(); ++i) w.check("grad/" + names[i], gd[i].to_host(), fx.host("train_D/grad/" + names[i]));
  Tensor r1 = r1_penalty(m, b);
  w.check("loss/D_R1", r1.to_host(), fx.host("train_D/loss/D_R1"));
  Tensor r1_total = ops::scale(ops::mean_all(r1), 16.f);
  w.check("r1_total", r1_total.to_host(), fx.host("train_D/r1_total"));
  auto gr = grad({r1_total}, dp);
  for (size_t i = 0; i < dp.size(); ++i) w.check("grad_R1/" + names[i], gr[i].to_host(), fx.host("train_D/grad_R1/" + names[i]));
  Adam opt;
  for (size_t i = 0; i < dp.size(); ++i) dp[i].set_grad(gd[i]);
  opt.add_group(dp, 0.002f * 16.f / 17.f, 0.f, float(std::pow(0.99, 16.0 / 17.0)), 1e-8f);
  opt.step();
  int compared = 0;
  for (auto& n : fx.names("train_D/adam_after/")) {
    std::string key = n.substr(19);
    w.check("adam_after/" + key, m.params().at(key).to_host(), fx.host(n));
    ++compared;
  }
  CHECK(compared > 0);
  std::printf("discriminator step + R1: worst %s at %.3f x tolerance\n", w.name.c_str(), w.e);
}

// Runs anywhere (no ../shared): the branch-by-branch gradients equal the gradients of the whole
// objective at once, on the tiny configuration with random weights, a random batch and fixed noise.
TEST_CASE("generator gradients branch by branch equal the whole objective's") {
  Model m(SemmConfig::tiny(), 5);
  m.set_fixed_noise(11);
  for (auto& [n, t] : m.params())  // non-zero noise strengths so every branch's noise path counts
    if (n.find("noise.weight") != std::string::npos) t.copy_from_host(std::vector<float>{0.05f}.data());
  Rng rng(21);
  const int B = 4;
  std::vector<float> label;
  for (int r = 0; r < B; ++r) {
    auto w = expression_weights29(3 * r);  // D's expression heads need one of the 20 key rows
    label.insert(label.end(), w.begin(), w.end());
    label.push_back(0.2f + 0.15f * float(r));
  }
  auto img = [&] { return rng.normal({B, 2, 256, 256}, 0.f, 0.05f); };
  TrainBatch b{img(), img(), label};
  std::vector<float> ages = {0.1f, 0.9f, 0.4f, 0.6f};
  std::vector<Tensor> params;
  for (auto& s : param_specs(m.config()))
    if (s.name[0] != 'D') params.push_back(m.params().at(s.name));
  LossTerms whole = generator_losses(m, b, ages);
  auto want = grad({whole.total}, params);
  std::vector<Tensor> got;
  LossTerms parts = generator_gradients(m, b, ages, params, got);
  CHECK(parts.total.to_host()[0] == doctest::Approx(whole.total.to_host()[0]).epsilon(1e-6));
  REQUIRE(got.size() == want.size());
  double worst = 0;
  for (size_t i = 0; i < want.size(); ++i) {
    auto g = got[i].to_host(), r = want[i].to_host();
    double mx = 0, d = 0;
    for (size_t j = 0; j < r.size(); ++j) mx = std::max(mx, double(std::fabs(r[j]))), d = std::max(d, double(std::fabs(g[j] - r[j])));
    worst = std::max(worst, d / (mx + 1e-12));
  }
  std::printf("branch-by-branch vs whole objective: worst relative gradient difference %.2e over %zu tensors\n", worst,
              want.size());
  CHECK(worst < 1e-4);
}
