// encode + decode latency at a configuration (paper by default) on the OpenCL device, beside the
// PyTorch twin (bench/torch_twin.py, when python3-torch is installed) on the same machine in the
// same run; the twin also checks that its output equals ours.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

#include "twin_io.h"
#include "semm/model.h"

using namespace semm;
using semm::bench::json_num;
using semm::bench::run;
namespace fs = std::filesystem;

namespace {
double now_ms() {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
void write_f32(const std::string& p, const std::vector<float>& v) {
  std::ofstream f(p, std::ios::binary);
  f.write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size() * 4));
}
}  // namespace

int main(int argc, char** argv) {
  std::string cfg = "paper";
  int reps = 3;
  std::vector<int> batches = {1, 8};
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--config" && i + 1 < argc) cfg = argv[++i];
    else if (a == "--reps" && i + 1 < argc) reps = std::atoi(argv[++i]);
    else if (a == "--quick") batches = {1}, reps = 1;
    else {
      std::printf("usage: bench_model [--config paper|small|tiny] [--reps N] [--quick]\n");
      return 2;
    }
  }
  auto& rt = Runtime::get();
  Model m(SemmConfig::by_name(cfg), 1);
  for (auto& [n, t] : m.params())  // non-zero noise strengths so the noise path is exercised
    if (n.find("noise.weight") != std::string::npos) t.copy_from_host(std::vector<float>{0.1f}.data());
  m.set_fixed_noise(2);
  fs::path dir = fs::temp_directory_path() / ("semm_bench_model_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  m.save((dir / "w.safetensors").string());
  m.save_noise((dir / "n.safetensors").string());
  bool have_torch = std::system("/usr/bin/python3 -c 'import torch' >/dev/null 2>&1") == 0;
  std::string src = fs::path(__FILE__).parent_path().string();
  std::printf("bench_model: config %s on %s; reference: %s\n", cfg.c_str(), rt.info().name.c_str(),
              have_torch ? "PyTorch CPU twin (bench/torch_twin.py)" : "none (python3-torch not installed)");
  std::printf("%-24s %12s %12s %9s %14s\n", "case", "ours ms", "torch ms", "speedup", "max|diff|");
  for (int B : batches) {
    Rng rng(10 + B);
    Tensor x = ops::concat({ops::clamp(rng.normal({B, 1, 256, 256}, -0.05f, 0.04f), -0.1f, 0.f), rng.normal({B, 1, 256, 256}, 0.f, 0.06f)}, 1);
    NoGrad ng;
    Tensor y = m.decode(m.encode(x));  // warm-up: kernel compiles, buffer pool
    rt.finish();
    rt.reset_profile();
    double best = 1e30;
    for (int r = 0; r < reps; ++r) {
      double t0 = now_ms();
      y = m.decode(m.encode(x));
      rt.finish();
      best = std::min(best, now_ms() - t0);
    }
    if (rt.profiling()) rt.print_profile(), rt.reset_profile();
    double ref = NAN, err = NAN;
    if (have_torch) {
      write_f32((dir / "x.f32").string(), x.to_host());
      write_f32((dir / "y.f32").string(), y.to_host());
      std::string out = run("/usr/bin/python3 " + src + "/torch_twin.py --weights " + (dir / "w.safetensors").string() +
                            " --noise " + (dir / "n.safetensors").string() + " --input " + (dir / "x.f32").string() +
                            " --ours " + (dir / "y.f32").string() + " --batch " + std::to_string(B) +
                            " --threads 2 --reps " + std::to_string(reps));
      ref = json_num(out, "ms");
      err = json_num(out, "max_abs_err");
    }
    std::string name = "encode_decode_" + cfg + "_b" + std::to_string(B);
    std::printf("%-24s %12.1f %12.1f %9.2f %14.3g\n", name.c_str(), best, ref, ref / best, err);
    if (std::isnan(ref))
      std::printf("BENCH case=%s unit=ms ours=%.2f ref=none speedup=none\n", name.c_str(), best);
    else
      std::printf("BENCH case=%s unit=ms ours=%.2f ref=%.2f speedup=%.3f\n", name.c_str(), best, ref, ref / best);
  }
  std::printf("peak device memory %.1f MiB\n", double(rt.memory().peak_in_use) / (1 << 20));
  fs::remove_all(dir);
  return 0;
}
