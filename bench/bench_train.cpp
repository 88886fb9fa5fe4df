// Time of one training iteration (one D step + one G step, lazy R1 amortised over its 16 D steps)
// at a configuration and pair count on the chosen OpenCL device, and the peak device memory.
#include <algorithm>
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
  int chunk = 0;  // --chunk-pairs K: the batch as sequential chunks of K pairs (gradient accumulation)
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--config" && i + 1 < argc) cfg = argv[++i];
    else if (a == "--pairs" && i + 1 < argc) pair_counts = {std::atoi(argv[++i])};
    else if (a == "--reps" && i + 1 < argc) reps = std::atoi(argv[++i]);
    else if (a == "--chunk-pairs" && i + 1 < argc) chunk = std::atoi(argv[++i]);
    else {
      std::printf("usage: bench_train [--config paper|small|tiny] [--pairs P] [--reps N] [--chunk-pairs K]\n");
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
    if (chunk > 0 && chunk < P) {
      if (P % chunk) {
        std::fprintf(stderr, "bench_train: --chunk-pairs %d does not divide %d pairs\n", chunk, P);
        return 2;
      }
      o.chunk_pairs.assign(size_t(P / chunk), chunk);
    }
    TrainerOptions plain_opt = o;
    o.r1_every = 1;  // every D step runs R1, so its cost is measured directly
    Trainer tr(m, o);
    Rng rng(3);
    std::vector<TrainBatch> b;
    if (o.chunk_pairs.empty()) b.push_back(random_batch(P, rng));
    for (int c : o.chunk_pairs) b.push_back(random_batch(c, rng));
    rt.reset_peak();
    tr.step(b), tr.step(b);  // warm-up: kernel builds, pool
    rt.finish();
    double d = 1e30, g = 1e30, r1 = 1e30, peak_d = 0, peak_r1 = 0, peak_g = 0;
    for (int k = 0; k < reps; ++k) {
      // D step without R1, then with (R1 cost = difference), then G
      Trainer plain(m, plain_opt);
      auto peak_mib = [&] { return double(rt.memory().peak_in_use) / (1 << 20); };
      rt.reset_peak();
      double t0 = now_s();
      plain.step(b);
      rt.finish();
      double t1 = now_s();
      peak_d = std::max(peak_d, peak_mib());
      rt.reset_peak();
      tr.step(b);  // D + R1 (calls_ is even again after the warm-up pair)
      rt.finish();
      double t2 = now_s();
      peak_r1 = std::max(peak_r1, peak_mib());
      rt.reset_peak();
      tr.step(b);  // G
      rt.finish();
      double t3 = now_s();
      peak_g = std::max(peak_g, peak_mib());
      d = std::min(d, t1 - t0), r1 = std::min(r1, (t2 - t1) - (t1 - t0)), g = std::min(g, t3 - t2);
    }
    double it = d + g + r1 / 16.0;
    const double peak = std::max({peak_d, peak_r1, peak_g});
    std::string name = "train_iter_" + cfg + "_p" + std::to_string(P) +
                       (o.chunk_pairs.empty() ? "" : "_chunks" + std::to_string(o.chunk_pairs.size()));
    std::printf("%-28s %10.2f %10.2f %10.2f %12.2f %12.0f\n", name.c_str(), d, g, r1, it, peak);
    std::printf("BENCH case=%s unit=s ours=%.3f ref=none speedup=none\n", name.c_str(), it);
    std::printf("BENCH case=%s_peak_memory unit=GB ours=%.3f ref=none speedup=none\n", name.c_str(), peak / 1024);
    std::printf("  peak MiB by step: D %.0f, D + R1 %.0f, G %.0f\n", peak_d, peak_r1, peak_g);
  }
  return 0;
}
