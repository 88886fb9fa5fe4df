// The SEMM networks against the original implementation: parameter counts and names, and every
// forward fixture of ../shared/golden/{small,full} (E codes, per-module traces, reconstruction,
// expression and age edits, discriminator logits / heads / features).
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include "semm/fixture.h"
#include "semm/networks.h"
#include "test_util.h"

using namespace semm;

namespace {
double worst_rel(const std::vector<float>& got, const std::vector<float>& want) {
  REQUIRE(got.size() == want.size());
  double m = 0, e = 0;
  for (float w : want) m = std::max(m, double(std::fabs(w)));
  for (size_t i = 0; i < got.size(); ++i) {
    double d = std::fabs(double(got[i]) - want[i]);
    if (!(d <= e)) e = std::isnan(d) ? 1e30 : d;
  }
  return e / (1e-4 * m + 1e-5);
}

struct Report {
  double worst = 0;
  std::string name;
  void check(const std::string& n, const Tensor& got, const Fixture& fx, const std::string& fname, int64_t rows = -1) {
    INFO("tensor " << n);
    std::vector<float> g = got.to_host(), w = fx.host(fname);
    if (rows >= 0) g.resize(size_t(rows) * (g.size() / size_t(got.dim(0))));
    double e = worst_rel(g, w);
    std::printf("    %-48s %.4f x tolerance\n", n.c_str(), e);
    CHECK_MESSAGE(e <= 1.0, n << " differs from the original: " << e << " x tolerance");
    if (e > worst) worst = e, name = n;
  }
};

ParamMap load_params(const Fixture& fx, const SemmConfig& c, bool with_d) {
  ParamMap p;
  for (auto& s : param_specs(c)) {
    if (!with_d && s.name[0] == 'D') continue;
    std::string f = "state_dict/" + s.name;
    REQUIRE_MESSAGE(fx.has(f), "fixture lacks " << s.name);
    REQUIRE_MESSAGE(fx.shape(f) == s.torch_shape, s.name << " shape " << shape_str(fx.shape(f)) << " vs ours "
                                                         << shape_str(s.torch_shape));
    p[s.name] = Tensor::from_host(fx.host(f), s.shape);
  }
  return p;
}

NoiseFn fixed_noise(const Fixture& fx) {
  return [&fx](const std::string& m, const Shape& s) {
    Tensor n = fx.tensor("noise/" + m);
    REQUIRE(n.dim(2) == s[2]);
    return n;  // (1, 1, H, W), broadcast over the batch
  };
}

void run_config(const std::string& cfg_name, const SemmConfig& c) {
  SEMM_REQUIRE_SHARED("golden networks");
  Fixture fx(semm::test::shared_dir() + "/golden/" + cfg_name);
  bool with_d = fx.has("state_dict/D.stylegan2_D.convs.0.Conv.weight");
  std::printf("  config %s (D weights %s)\n", cfg_name.c_str(), with_d ? "present" : "omitted");
  ParamMap p = load_params(fx, c, with_d);
  NoGrad ng;
  Report r;
  Tensor real = fx.tensor("batch/real");
  std::map<std::string, Tensor> trace_e, trace_g;
  Latent z = nets::encode(p, c, real, [&](const std::string& n, const Tensor& t) { trace_e[n] = t; });
  r.check("E.sp", z.sp, fx, "forward/E.sp");
  r.check("E.gl", z.gl, fx, "forward/E.gl");
  for (auto& [n, t] : trace_e)
    if (fx.has("trace/E/" + n)) r.check("trace/E/" + n, ops::narrow(t, 0, 0, 1), fx, "trace/E/" + n);
  Tensor recon = nets::decode(p, c, z, fixed_noise(fx), [&](const std::string& n, const Tensor& t) { trace_g[n] = t; });
  r.check("recon", recon, fx, "forward/recon");
  int traced = 0;
  for (auto& [n, t] : trace_g)
    if (fx.has("trace/G/" + n)) r.check("trace/G/" + n, ops::narrow(t, 0, 0, 1), fx, "trace/G/" + n), ++traced;
  CHECK(traced == int(fx.names("trace/G/").size()));
  // edits of sample 0, as evaluation/scan_image_editing_evaluator does them
  Latent z0{ops::narrow(z.sp, 0, 0, 1), ops::narrow(z.gl, 0, 0, 1)};
  Latent z3{ops::concat({z0.sp, z0.sp, z0.sp}, 0), ops::concat({z0.gl, z0.gl, z0.gl}, 0)};
  Latent ze = nets::transform_expression(p, c, z3, fx.tensor("forward/exp_edit/label"));
  r.check("exp_edit/sp", ze.sp, fx, "forward/exp_edit/sp");
  r.check("exp_edit/gl", ze.gl, fx, "forward/exp_edit/gl");
  r.check("exp_edit/out", nets::decode(p, c, ze, fixed_noise(fx)), fx, "forward/exp_edit/out");
  Tensor age = ops::narrow(fx.tensor("forward/age_edit/label"), 1, 29, 1);
  Latent za = nets::transform_age(p, c, z3, age);
  r.check("age_edit/sp", za.sp, fx, "forward/age_edit/sp");
  r.check("age_edit/gl", za.gl, fx, "forward/age_edit/gl");
  r.check("age_edit/out", nets::decode(p, c, za, fixed_noise(fx)), fx, "forward/age_edit/out");
  if (with_d) {
    auto label = fx.host("batch/label");
    for (const char* which : {"D.real", "D.recon"}) {
      std::string b = std::string("forward/") + which + "/";
      auto d = nets::discriminate(p, c, std::string(which) == "D.real" ? real : recon, true);
      r.check(std::string(which) + "/logits", d.logits, fx, b + "logits");
      std::vector<int> ei, ai;
      auto fe = fx.host("forward/D.real/exp_idx"), fa = fx.host("forward/D.real/age_idx");
      for (int64_t i = 0; i < real.dim(0); ++i) {
        ei.push_back(int(fe[size_t(i)]));
        ai.push_back(nets::age_group(c, label[size_t(i * 30 + 29)]));
        CHECK(ai.back() == int(fa[size_t(i)]));
      }
      auto [pe, pa] = nets::select_heads(c, d.logits, ei, ai);
      r.check(std::string(which) + "/pred_exp", pe, fx, b + "pred_exp");
      r.check(std::string(which) + "/pred_age", pa, fx, b + "pred_age");
      for (int f = 0; f < 7; ++f) {
        std::string fn = b + "feat" + std::to_string(f);
        if (fx.has(fn)) r.check(std::string(which) + "/feat" + std::to_string(f), d.features[size_t(f)], fx, fn);
      }
    }
  }
  std::printf("  worst: %s at %.4f x tolerance (1e-4 max|golden| + 1e-5)\n", r.name.c_str(), r.worst);
}
}  // namespace

TEST_CASE("parameter counts of every configuration") {
  SemmConfig p = SemmConfig::paper();
  CHECK(param_count(p, "E") == 4274312);
  CHECK(param_count(p, "G") == 1395016);
  CHECK(param_count(p, "D") == 15321627);
  CHECK(param_count(p, "TExp") == 1110016);
  CHECK(param_count(p, "TAge") == 1645696);
  SemmConfig s = SemmConfig::small();
  CHECK(param_count(s, "E") == 49820);
  CHECK(param_count(s, "G") == 89008);
  CHECK(param_count(s, "D") == 24063);
  CHECK(param_count(s, "TExp") == 53056);
  CHECK(param_count(s, "TAge") == 39328);
  SemmConfig t = SemmConfig::tiny();
  int64_t total = 0;
  for (const char* n : {"E", "G", "D", "TExp", "TAge"}) total += param_count(t, n);
  std::printf("tiny config: %lld parameters\n", (long long)total);
  CHECK(total > 0);
  CHECK(nets::noise_modules(p).size() == 14);
  CHECK(SemmConfig::from_metadata(t.to_metadata()).to_metadata() == t.to_metadata());
}

TEST_CASE("parameter names and shapes are the original state-dict keys") {
  SEMM_REQUIRE_SHARED("state-dict keys");
  Fixture fx(semm::test::shared_dir() + "/golden/small");
  auto specs = param_specs(SemmConfig::small());
  std::set<std::string> ours;
  for (auto& s : specs) {
    ours.insert(s.name);
    CHECK_MESSAGE(fx.has("state_dict/" + s.name), "not an original key: " << s.name);
  }
  // every original parameter is ours; what remains are buffers (blur kernels, age_cluster, counters, roi_mask)
  for (auto& n : fx.names("state_dict/")) {
    std::string k = n.substr(11);
    bool buffer = k.find("kernel") != std::string::npos || k == "D.age_cluster" || k == "num_discriminator_iters" ||
                  k == "roi_mask";
    CHECK_MESSAGE((buffer || ours.count(k)), "original parameter we lack: " << k);
  }
}

TEST_CASE("small config: every forward fixture matches the original") { run_config("small", SemmConfig::small()); }

TEST_CASE("paper config: every forward fixture present matches the original") { run_config("full", SemmConfig::paper()); }
