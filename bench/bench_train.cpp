// Time of one training iteration (one D step + one G step, lazy R1 amortised over its 16 D steps)
// at a configuration and pair count on the chosen OpenCL device, and the peak device memory.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "semm/expressions.h"
#include "semm/trainer.h"

using namespace semm;

namespace {
double now_s() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }
TrainBatch random_batch(int pairs, Rng& rng) {
  int B = 2 * pairs;
  std::vector<float> label;
  for (int r = 0; r < B; ++r) {
    auto w = expression_weights29(r % 20);
    label.insert(label.end(), w.begin(), w.end());
    label.push_back(0.1f + 0.8f * float(r) / float(B));
  }
  auto img = [&] {
    return ops::concat({ops::clamp(rng.normal({B, 1, 256, 256}, -0.05f, 0.04f), -0.1f, 0.f), rng.normal({B, 1, 256, 256}, 0.f, 0.06f)}, 1);
  };
  return {img(), img(), label};
}
}  // namespace

int main(int argc, char** argv) {
  std::string cfg = "paper";
  std::vector<int> pair_counts = {2, 8};
  int reps = 1;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--config" && i + 1 < argc) cfg = argv[++i];
    else if (a == "--pairs" && i + 1 < argc) pair_counts = {std::atoi(argv[++i])};
    else if (a == "--reps" && i + 1 < argc) reps = std::atoi(argv[++i]);
    else {
      std::printf("usage: bench_train [--config paper|small|tiny] [--pairs P] [--reps N]\n");
      return 2;
    }
  }
  auto& rt = Runtime::get();
  std::printf("bench_train: config %s on %s (reference: none in this program; see the notes)\n", cfg.c_str(),
              rt.info().name.c_str());
  std::printf("%-28s %10s %10s %10s %12s %12s\n", "case", "D step s", "G step s", "R1 s", "iteration s", "peak MiB");
  for (int P : pair_counts) {
    Model m(SemmConfig::by_name(cfg), 1);
    TrainerOptions o;
    o.r1_every = 1;  // every D step runs R1, so its cost is measured directly
    Trainer tr(m, o);
    Rng rng(3);
    TrainBatch b = random_batch(P, rng);
    rt.reset_peak();
    tr.step(b), tr.step(b);  // warm-up: kernel builds, pool
    rt.finish();
    double d = 1e30, g = 1e30, r1 = 1e30;
    for (int k = 0; k < reps; ++k) {
      // D step without R1, then with (R1 cost = difference), then G
      Trainer plain(m, TrainerOptions{});
      double t0 = now_s();
      plain.step(b);
      rt.finish();
      double t1 = now_s();
      tr.step(b);  // D + R1 (calls_ is even again after the warm-up pair)
      rt.finish();
      double t2 = now_s();
      tr.step(b);  // G
      rt.finish();
      double t3 = now_s();
      d = std::min(d, t1 - t0), r1 = std::min(r1, (t2 - t1) - (t1 - t0)), g = std::min(g, t3 - t2);
    }
    double it = d + g + r1 / 16.0;
    double peak = double(rt.memory().peak_in_use) / (1 << 20);
    std::string name = "train_iter_" + cfg + "_p" + std::to_string(P);
    std::printf("%-28s %10.2f %10.2f %10.2f %12.2f %12.0f\n", name.c_str(), d, g, r1, it, peak);
    std::printf("BENCH case=%s unit=s ours=%.3f ref=none speedup=none\n", name.c_str(), it);
    std::printf("BENCH case=%s_peak_memory unit=GB ours=%.3f ref=none speedup=none\n", name.c_str(), peak / 1024);
  }
  return 0;
}
