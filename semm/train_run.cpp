#include "semm/train_run.h"

#include <opencv2/imgcodecs.hpp>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "preprocess/dataset.h"
#include "preprocess/map_io.h"
#include "preprocess/synthetic.h"
#include "semm/train_eval.h"
#include "semm/train_log.h"
#include "semm/trainer.h"

namespace semm {

namespace fs = std::filesystem;

namespace {
std::atomic<int> g_signal{0};
extern "C" void on_signal(int s) { g_signal = s; }

TrainBatch upload(const prep::Batch& b) {
  int B = 2 * b.pairs;
  return {Tensor::from_host(b.real, {B, 2, 256, 256}), Tensor::from_host(b.real_swap, {B, 2, 256, 256}), b.label};
}

void write_png(const std::string& path, const cv::Mat& img) {
  std::vector<uchar> buf;
  cv::imencode(".png", img, buf);
  write_file_atomic(path, std::string(buf.begin(), buf.end()));
}

std::string describe_options(const TrainRunOptions& o, const SemmConfig& c, const std::string& data) {
  std::ostringstream s;
  s << "data " << data << "\nconfig " << o.config << "\niters " << o.iters << "\npairs_per_step " << o.pairs << "\nseed "
    << o.seed << "\ncheckpoint_every " << o.checkpoint_every << "\nfreeze_tage " << o.freeze_tage << "\nlr 0.002\n"
    << "betas_G 0 0.99\nbetas_D 0 0.99^(16/17)\nr1_every 16\ndevice " << Runtime::get().info().name << "\n";
  for (auto& [k, v] : c.to_metadata()) s << k << " " << v << "\n";
  return s.str();
}
}  // namespace

int run_training(const TrainRunOptions& o) {
  try {
    if (!o.device.empty()) Runtime::init(o.device);
    fs::create_directories(o.out);
    std::string data = o.data;
    if (o.synthetic_ids > 0) {
      data = (fs::path(o.out) / "synthetic").string();
      if (!fs::exists(fs::path(data) / "info_list.txt")) {
        std::fprintf(stderr, "semm train: writing %d synthetic identities to %s\n", o.synthetic_ids, data.c_str());
        prep::write_synthetic_dataset(data, o.synthetic_ids, o.seed);
      }
    }
    SemmConfig cfg = SemmConfig::by_name(o.config);
    Model model(cfg, o.seed);
    TrainerOptions topt;
    topt.freeze_tage = o.freeze_tage;
    topt.seed = o.seed;
    Trainer tr(model, topt);
    prep::DatasetOptions dopt;
    dopt.root = data;
    dopt.clean_list = o.clean_list;
    dopt.info_list = o.info_list;
    dopt.pairs_per_batch = o.pairs;
    dopt.seed = o.seed;
    prep::FaceScapeDataset ds(dopt);
    const std::string latest = (fs::path(o.out) / "latest.safetensors").string();
    if (o.resume) {
      if (!fs::exists(latest)) throw std::runtime_error(latest + ": nothing to resume (no checkpoint)");
      auto meta = tr.load(latest);
      if (meta["pairs_per_step"] != std::to_string(o.pairs) || meta["seed"] != std::to_string(o.seed))
        throw std::runtime_error(latest + ": resume with the run's own --batch and --seed (" + meta["pairs_per_step"] +
                                 ", " + meta["seed"] + ")");
      ds.set_rng_state(meta.at("data_state"));
      std::fprintf(stderr, "semm train: resumed %s at iteration %ld\n", latest.c_str(), tr.calls() / 2);
    } else if (fs::exists(latest)) {
      throw std::runtime_error(latest + " exists: pass --resume to continue it, or choose another --out");
    }
    write_file_atomic((fs::path(o.out) / "config.txt").string(), describe_options(o, cfg, data));
    fs::create_directories(fs::path(o.out) / "samples");
    LossLog log((fs::path(o.out) / "losses.csv").string(), tr.calls());
    std::vector<HeldOutSample> heldout;
    if (o.synthetic_ids > 0 && o.heldout_ids > 0) {
      heldout = synthetic_heldout(o.heldout_ids, o.seed + 1000003);
      EvalResult e = evaluate(model, heldout);
      std::fprintf(stderr, "held-out synthetic (%d maps) before: reconstruction L1 (displacement) %.5f, line F1@1px %.3f\n",
                   e.n, e.l1_disp, e.f1_1px);
    }
    auto checkpoint = [&](long iter) {
      tr.save(latest, {{"data_state", ds.rng_state()}, {"iteration", std::to_string(iter)},
                       {"pairs_per_step", std::to_string(o.pairs)}, {"seed", std::to_string(o.seed)}});
      log.plot((fs::path(o.out) / "loss_curve.png").string());
    };
    auto sheet = [&](long iter) {
      HeldOutSample s;
      if (!heldout.empty()) s = heldout[1];
      else {
        auto x = ds.item(ds.samples()[0].id, ds.samples()[0].exp);  // [x_s, x_d]
        s.x = cv::Mat(256, 256, CV_32F, x.data() + 65536).clone();
        s.lines = prep::read_line_map(ds.samples()[0].line_path);
      }
      char name[64];
      std::snprintf(name, sizeof name, "iter_%07ld.png", iter);
      write_png((fs::path(o.out) / "samples" / name).string(), sample_sheet(model, s));
    };
    g_signal = 0;
    auto old_int = std::signal(SIGINT, on_signal);
    auto old_term = std::signal(SIGTERM, on_signal);
    long iter = tr.calls() / 2, started = iter;
    const long sample_every = o.sample_every > 0 ? o.sample_every : o.checkpoint_every;
    ProgressBar bar(o.iters, iter, o.progress);
    auto t0 = std::chrono::steady_clock::now();
    int rc = 0;
    std::map<std::string, float> shown;
    while (iter < o.iters) {
      double minutes = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / 60;
      bool timed_out = o.max_minutes > 0 && minutes >= o.max_minutes;
      if (g_signal || (o.stop_after >= 0 && iter - started >= o.stop_after) || timed_out) {
        bar.finish();
        checkpoint(iter);
        if (timed_out) {
          std::fprintf(stderr, "semm train: time budget reached at iteration %ld; checkpoint %s\n", iter, latest.c_str());
          break;
        }
        std::fprintf(stderr, "semm train: interrupted at iteration %ld; checkpoint written to %s (resume with --resume)\n",
                     iter, latest.c_str());
        rc = 130;
        break;
      }
      for (int k = 0; k < 2; ++k) {  // one D step, then one G step, each on its own minibatch
        long call = tr.calls();
        StepReport r = tr.step(upload(ds.next_batch()));
        log.add(call, iter, r.generator, r.losses);
        if (r.generator) shown = {{"G", r.losses["total"]}, {"L1d", r.losses["G_L1_dpmap"]}, {"FM", r.losses["G_FM"]}};
        else shown["D"] = r.losses["total"];
      }
      ++iter;
      bar.update(iter, shown);
      if (iter % o.checkpoint_every == 0 || iter == o.iters) checkpoint(iter);
      if (sample_every > 0 && (iter % sample_every == 0 || iter == o.iters)) sheet(iter);
    }
    bar.finish();
    std::signal(SIGINT, old_int);
    std::signal(SIGTERM, old_term);
    if (rc == 0) {
      if (!heldout.empty()) {
        EvalResult e = evaluate(model, heldout);
        std::fprintf(stderr, "held-out synthetic (%d maps) after %ld iterations: reconstruction L1 (displacement) %.5f, line F1@1px %.3f\n",
                     e.n, iter, e.l1_disp, e.f1_1px);
      }
      std::fprintf(stderr, "semm train: done, %ld iterations; %s\n", iter, latest.c_str());
    }
    return rc;
  } catch (const NonFiniteError& e) {
    std::fprintf(stderr, "\nsemm train: stopped: %s; the last good checkpoint is kept\n", e.what());
    return 3;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "\nsemm train: %s\n", e.what());
    return 1;
  }
}

}  // namespace semm
