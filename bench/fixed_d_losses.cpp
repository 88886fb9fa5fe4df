// The generator's losses of several checkpoints against one fixed discriminator.
//
// The feature-matching terms that semm train logs compare D's features of the fakes and the
// reals with the D of that same iteration, so they move with D as well as with G (a D that
// separates better has larger feature differences). Scoring every G against one D separates
// the two: if G learns to match features, its FM terms fall under a fixed D.
//
//   fixed_d_losses --data DIR --d CKPT [--batches N] [--pairs P] [--seed S] [--clean-list F]
//                  [--info-list F] G...
// G: a checkpoint (semm train's latest.safetensors, or any model file), or init:<config>:<seed>
// for the weights semm train starts from (--config, --seed). Every G is scored on the same N
// batches (training split, sampler seed S), the same target ages and the same fixed noise maps;
// prints the means of each generator term per G.
#include <cstdio>
#include <cstdlib>
#include <map>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "host/autograd.h"
#include "preprocess/dataset.h"
#include "semm/losses.h"
#include "semm/model.h"

using namespace semm;

namespace {

Model load_g(const std::string& spec) {
  if (spec.rfind("init:", 0) == 0) {
    const size_t c = spec.find(':', 5);
    if (c == std::string::npos) throw std::runtime_error(spec + ": expected init:<config>:<seed>");
    return Model(SemmConfig::by_name(spec.substr(5, c - 5)), std::stoull(spec.substr(c + 1)));
  }
  return Model::load(spec);
}

int usage() {
  std::fprintf(stderr,
               "usage: fixed_d_losses --data DIR --d CKPT [--batches N] [--pairs P] [--seed S] [--clean-list F] "
               "[--info-list F] G...\n  G: a checkpoint or init:<config>:<seed>\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string data, d_path, clean, info;
  int batches = 8, pairs = 2;
  uint64_t seed = 7;
  std::vector<std::string> gs;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) throw std::runtime_error(a + " needs a value");
      return argv[++i];
    };
    try {
      if (a == "--data") data = next();
      else if (a == "--d") d_path = next();
      else if (a == "--batches") batches = std::stoi(next());
      else if (a == "--pairs") pairs = std::stoi(next());
      else if (a == "--seed") seed = std::stoull(next());
      else if (a == "--clean-list") clean = next();
      else if (a == "--info-list") info = next();
      else if (a.rfind("--", 0) == 0) return usage();
      else gs.push_back(a);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "fixed_d_losses: %s\n", e.what());
      return 2;
    }
  }
  if (data.empty() || d_path.empty() || gs.empty() || batches < 1 || pairs < 1) return usage();
  try {
    const Model dm = Model::load(d_path);
    prep::DatasetOptions o;
    o.root = data, o.clean_list = clean, o.info_list = info;
    o.pairs_per_batch = pairs, o.seed = seed, o.prefetch = 0;
    prep::FaceScapeDataset ds(o);
    std::vector<TrainBatch> bs;
    std::vector<std::vector<float>> ages;
    std::mt19937_64 g(seed);
    std::uniform_real_distribution<float> u(0.f, 1.f);
    for (int k = 0; k < batches; ++k) {
      const prep::Batch b = ds.next_batch();
      const int B = 2 * b.pairs;
      bs.push_back({Tensor::from_host(b.real, {B, 2, 256, 256}), Tensor::from_host(b.real_swap, {B, 2, 256, 256}), b.label});
      std::vector<float> a(static_cast<size_t>(B));
      for (float& v : a) v = u(g);
      ages.push_back(a);
    }
    std::printf("D: %s; %d batches of %d pairs from %s (sampler seed %llu)\n", d_path.c_str(), batches, pairs,
                data.c_str(), (unsigned long long)seed);
    std::vector<std::string> cols;
    for (const std::string& spec : gs) {
      Model m = load_g(spec);
      if (m.config().to_metadata() != dm.config().to_metadata())
        throw std::runtime_error(spec + ": configuration differs from the D checkpoint's " + d_path);
      for (auto& [name, t] : dm.params())
        if (name.rfind("D.", 0) == 0) m.params().at(name) = t;
      m.set_fixed_noise(seed);
      std::map<std::string, double> sum;
      NoGrad ng;
      for (int k = 0; k < batches; ++k)
        for (auto& [name, v] : generator_losses(m, bs[size_t(k)], ages[size_t(k)]).values()) sum[name] += v;
      if (cols.empty()) {
        for (auto& [name, v] : sum) cols.push_back(name);
        std::printf("%-48s", "G");
        for (auto& c : cols) std::printf(" %14s", c.c_str());
        std::printf("\n");
      }
      std::printf("%-48s", spec.size() > 48 ? ("..." + spec.substr(spec.size() - 45)).c_str() : spec.c_str());
      for (auto& c : cols) std::printf(" %14.5f", sum[c] / batches);
      std::printf("\n");
      std::fflush(stdout);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fixed_d_losses: %s\n", e.what());
    return 1;
  }
  return 0;
}
