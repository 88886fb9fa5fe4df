// The training loop: an interrupted and resumed run ends bit-identical to an uninterrupted one,
// R1 runs on its schedule, non-finite values stop a step before any update.
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "preprocess/synthetic.h"
#include "semm/train_eval.h"
#include "semm/train_run.h"
#include "semm/expressions.h"
#include "semm/trainer.h"

using namespace semm;
namespace fs = std::filesystem;

namespace {
std::string tmp(const std::string& n) {
  fs::path p = fs::path(SEMM_BINARY_DIR) / "test_tmp" / n;
  fs::remove_all(p);
  return p.string();
}
std::string slurp(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}
TrainRunOptions small_run(const std::string& out, const std::string& data) {
  TrainRunOptions o;
  o.data = data;
  o.out = out;
  o.config = "tiny";
  o.iters = 3;
  o.pairs = 1;
  o.seed = 5;
  o.checkpoint_every = 100;
  o.sample_every = 100;
  o.progress = false;
  o.heldout_ids = 0;
  return o;
}
}  // namespace

TEST_CASE("an interrupted and resumed run ends with the uninterrupted run's exact state") {
  std::string data = tmp("train_data");
  prep::write_synthetic_dataset(data, 3, 11);
  std::string a = tmp("run_a"), b = tmp("run_b");
  REQUIRE(run_training(small_run(a, data)) == 0);
  TrainRunOptions ob = small_run(b, data);
  ob.stop_after = 1;  // as if SIGINT arrived after the first iteration
  REQUIRE(run_training(ob) == 130);
  REQUIRE(fs::exists(b + "/latest.safetensors"));
  ob.stop_after = -1;
  ob.resume = true;
  REQUIRE(run_training(ob) == 0);
  SafetensorsFile fa = read_safetensors(a + "/latest.safetensors"), fb = read_safetensors(b + "/latest.safetensors");
  REQUIRE(fa.tensors.size() == fb.tensors.size());
  size_t same = 0;
  for (auto& [n, t] : fa.tensors) same += fb.tensors.count(n) && fb.tensors.at(n).data == t.data;
  CHECK(same == fa.tensors.size());  // weights and both Adam states, bit for bit
  CHECK(fa.metadata.at("calls") == "6");
  CHECK(fa.metadata.at("rng_offset") == fb.metadata.at("rng_offset"));
  CHECK(fa.metadata.at("data_state.0") == fb.metadata.at("data_state.0"));
  CHECK(fa.metadata.at("noise_offset") == fb.metadata.at("noise_offset"));
  CHECK(slurp(a + "/losses.csv") == slurp(b + "/losses.csv"));
  CHECK(fs::exists(a + "/loss_curve.png"));
  CHECK(fs::exists(a + "/samples/iter_0000003.png"));
  // a run directory with a checkpoint is not silently overwritten
  CHECK(run_training(small_run(a, data)) == 1);
}

TEST_CASE("trainer: lazy R1 on schedule, finite checks before the update") {
  Model m(SemmConfig::tiny(), 1);
  TrainerOptions o;
  o.r1_every = 1;
  Trainer tr(m, o);
  Rng rng(2);
  std::vector<float> label;
  for (int r = 0; r < 2; ++r) {
    auto w = expression_weights29(r * 3);
    label.insert(label.end(), w.begin(), w.end());
    label.push_back(0.3f);
  }
  TrainBatch b{ops::clamp(rng.normal({2, 2, 256, 256}, 0.f, 0.05f), -0.1f, 0.1f), rng.normal({2, 2, 256, 256}, 0.f, 0.05f), label};
  StepReport d = tr.step(b);
  CHECK(!d.generator);
  CHECK(d.r1);
  CHECK(d.losses.count("D_R1"));
  CHECK(std::isfinite(d.grad_sq));
  StepReport g = tr.step(b);
  CHECK(g.generator);
  CHECK(g.losses.count("G_L1_seg"));
  // a NaN weight: the step throws and no parameter moves
  Tensor w = m.params().at("E.FromRGB.Conv.weight");
  auto v = w.to_host();
  v[0] = NAN;
  w.copy_from_host(v.data());
  auto before = m.params().at("G.ToRGB.bias").to_host();
  CHECK_THROWS_AS(tr.step(b), NonFiniteError);
  CHECK(m.params().at("G.ToRGB.bias").to_host() == before);
}

TEST_CASE("df_in_range_fraction: the share of the distance-field output inside its clamp") {
  Model m(SemmConfig::by_name("tiny"), 2);
  // ToRGB without weights outputs its bias: DF bias -0.05 is inside (-0.1, 0) everywhere, 0.5 and -0.5 nowhere
  Tensor& w = m.params().at("G.ToRGB.conv.weight");
  w = Tensor::zeros(w.shape());
  Tensor x = Tensor::from_host(std::vector<float>(size_t(2) * 2 * 65536, -0.02f), {2, 2, 256, 256});
  for (float bias : {-0.05f, 0.5f, -0.5f}) {
    m.params().at("G.ToRGB.bias") = Tensor::from_host({bias, 0.f}, {1, 2, 1, 1});
    CHECK(df_in_range_fraction(m, x) == (bias == -0.05f ? 1.0 : 0.0));
  }
  // with its initial weights the output varies over the map: a share strictly between 0 and 1
  Model m3(SemmConfig::by_name("small"), 3);
  const double f = df_in_range_fraction(m3, x);
  CHECK(f > 0.0);
  CHECK(f < 1.0);
}
