// Time of one training iteration (one D step + one G step, lazy R1 amortised over its 16 D steps)
// at a configuration and pair count on the chosen OpenCL device, and the peak device memory; beside
// it the same iteration in the PyTorch CPU twin (bench/torch_train_twin.py, when python3-torch is
// installed; --no-torch skips it) on the same machine in the same run, with our weights.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <sys/resource.h>
#include <unistd.h>

#include "twin_io.h"
#include "semm/expressions.h"
#include "semm/trainer.h"

using namespace semm;
using semm::bench::json_num;
using semm::bench::run;
namespace fs = std::filesystem;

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
  bool torch_ref = true;
  bool profile_g = false;  // --profile-g: the SEMM_PROFILE table covers the (last) G step only
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--config" && i + 1 < argc) cfg = argv[++i];
    else if (a == "--pairs" && i + 1 < argc) pair_counts = {std::atoi(argv[++i])};
    else if (a == "--reps" && i + 1 < argc) reps = std::atoi(argv[++i]);
    else if (a == "--chunk-pairs" && i + 1 < argc) chunk = std::atoi(argv[++i]);
    else if (a == "--no-torch") torch_ref = false;
    else if (a == "--profile-g") profile_g = true;
    else {
      std::printf("usage: bench_train [--config paper|small|tiny] [--pairs P] [--reps N] [--chunk-pairs K] [--no-torch] [--profile-g]\n");
      return 2;
    }
  }
  auto& rt = Runtime::get();
  const bool have_torch = torch_ref && std::system("/usr/bin/python3 -c 'import torch' >/dev/null 2>&1") == 0;
  const std::string src = fs::path(__FILE__).parent_path().string();
  fs::path dir = fs::temp_directory_path() / ("semm_bench_train_" + std::to_string(::getpid()));
  std::printf("bench_train: config %s on %s; reference: %s\n", cfg.c_str(), rt.info().name.c_str(),
              have_torch ? "PyTorch CPU twin (bench/torch_train_twin.py, 2 threads, one warm-up-free iteration, "
                           "peak = its process peak RSS)"
                         : torch_ref ? "none (python3-torch not installed)" : "none (--no-torch)");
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
    {  // ... and a D step of a fresh trainer, as each rep below makes one: its Adam state's
       // arenas stay in the pool, so the timed steps pay no first-touch page faults
      Trainer warm(m, plain_opt);
      warm.step(b);
    }
    rt.finish();
    rt.reset_profile();  // SEMM_PROFILE: steady state only (warm-up launches pay first-touch page faults)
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
      if (profile_g) rt.reset_profile();  // SEMM_PROFILE table of the G step alone
      tr.step(b);  // G
      rt.finish();
      double t3 = now_s();
      peak_g = std::max(peak_g, peak_mib());
      d = std::min(d, t1 - t0), r1 = std::min(r1, (t2 - t1) - (t1 - t0)), g = std::min(g, t3 - t2);
    }
    double it = d + g + r1 / 16.0;
    // the memory the device holds: the pool's arenas (live blocks and free ones), at most since the warm-up
    const double peak = double(rt.memory().peak_held) / (1 << 20);
    std::string name = "train_iter_" + cfg + "_p" + std::to_string(P) +
                       (o.chunk_pairs.empty() ? "" : "_chunks" + std::to_string(o.chunk_pairs.size()));
    std::printf("%-28s %10.2f %10.2f %10.2f %12.2f %12.0f\n", name.c_str(), d, g, r1, it, peak);
    std::fflush(stdout);
    // the twin: the same weights (after our steps), its own random batch of the same size, fresh noise
    double t_it = NAN, t_peak = NAN;
    if (have_torch) {
      rt.empty_cache();  // the pool's cached buffers back to the system: the twin needs the memory
      fs::create_directories(dir);
      const std::string w = (dir / "w.safetensors").string();
      m.save(w);
      std::string out = run("/usr/bin/python3 " + src + "/torch_train_twin.py --weights " + w + " --pairs " +
                            std::to_string(P) + " --threads 2 --r1");
      fs::remove(w);
      t_it = json_num(out, "iteration_s"), t_peak = json_num(out, "peak_rss_gib");
      if (std::isnan(t_it)) {
        std::printf("  torch twin failed: %s\n", out.c_str());
      } else {
        std::printf("  twin: %s", out.c_str());
        std::printf("%-28s %10.2f %10.2f %10.2f %12.2f %12.0f\n", "  PyTorch twin",
                    json_num(out, "d_step_s"), json_num(out, "g_step_s"), json_num(out, "r1_step_s"), t_it,
                    t_peak * 1024);
      }
    }
    if (std::isnan(t_it)) {
      std::printf("BENCH case=%s unit=s ours=%.3f ref=none speedup=none\n", name.c_str(), it);
      std::printf("BENCH case=%s_peak_memory unit=GB ours=%.3f ref=none speedup=none\n", name.c_str(), peak / 1024);
    } else {
      std::printf("BENCH case=%s unit=s ours=%.3f ref=%.3f speedup=%.3f\n", name.c_str(), it, t_it, t_it / it);
      std::printf("BENCH case=%s_peak_memory unit=GB ours=%.3f ref=%.3f speedup=%.3f\n", name.c_str(), peak / 1024,
                  t_peak, t_peak / (peak / 1024));
    }
    std::printf("  peak MiB in live tensors by step: D %.0f, D + R1 %.0f, G %.0f\n", peak_d, peak_r1, peak_g);
    const auto ms = rt.memory();
    std::printf("  pool: %.0f MiB in use, %.0f MiB cached, peak held (in use + cached) %.0f MiB, %zu allocations\n",
                double(ms.in_use) / (1 << 20), double(ms.cached) / (1 << 20), double(ms.peak_held) / (1 << 20),
                ms.allocations);
    struct rusage ru {};
    getrusage(RUSAGE_SELF, &ru);
    std::printf("  this process's peak RSS so far: %.0f MiB (host memory; on a CPU OpenCL device it holds the device "
                "buffers too)\n", double(ru.ru_maxrss) / 1024);
  }
  fs::remove_all(dir);
  return 0;
}
