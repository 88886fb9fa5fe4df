#include "semm/train_run.h"

#include <opencv2/imgcodecs.hpp>

#include <atomic>
#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>

#include "preprocess/dataset.h"
#include "preprocess/map_io.h"
#include "preprocess/synthetic.h"
#include "semm/train_eval.h"
#include "semm/train_log.h"
#include "semm/distributed.h"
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
    << o.seed << "\ncheckpoint_every " << o.checkpoint_every << "\nfreeze_tage " << o.freeze_tage << "\nlr " << o.lr << "\n"
    << "betas_G 0 0.99\nbetas_D 0 0.99^(16/17)\nr1_every 16\ndevice " << Runtime::get().info().name << "\n";
  for (auto& [k, v] : c.to_metadata()) s << k << " " << v << "\n";
  return s.str();
}
}  // namespace

int run_training(const TrainRunOptions& o) {
  Comm& comm = Comm::world();
  const bool root = comm.rank() == 0;
  try {
    // one device per rank: --device may list them, indexed by the node-local rank
    std::string device = o.device;
    if (device.find(',') != std::string::npos) {
      std::vector<std::string> devs;
      std::stringstream ss(device);
      for (std::string d; std::getline(ss, d, ',');) devs.push_back(d);
      device = devs[size_t(comm.local_rank()) % devs.size()];
    }
    if (!device.empty()) Runtime::init(device);
    // chunk layout: one chunk per rank under mpirun, or --chunks in one process
    std::vector<int> chunk_pairs, local;
    if (comm.distributed()) {
      chunk_pairs = o.pairs_per_rank.empty() ? std::vector<int>(size_t(comm.size()), o.pairs) : o.pairs_per_rank;
      if (int(chunk_pairs.size()) != comm.size())
        throw std::invalid_argument("--pairs-per-rank lists " + std::to_string(chunk_pairs.size()) + " ranks, the job has " +
                                    std::to_string(comm.size()));
      local = {comm.rank()};
    } else if (!o.chunks.empty()) {
      chunk_pairs = o.chunks;
      for (size_t c = 0; c < chunk_pairs.size(); ++c) local.push_back(int(c));
    } else {
      chunk_pairs = {o.pairs};
      local = {0};
    }
    const int n_chunks = int(chunk_pairs.size());
    int total_pairs = 0;
    for (int p : chunk_pairs) total_pairs += p;
    if (root) fs::create_directories(o.out);
    std::string data = o.data;
    if (o.synthetic_ids > 0) {
      data = (fs::path(o.out) / "synthetic").string();
      if (root && !fs::exists(fs::path(data) / "info_list.txt")) {
        std::fprintf(stderr, "semm train: writing %d synthetic identities to %s\n", o.synthetic_ids, data.c_str());
        prep::write_synthetic_dataset(data, o.synthetic_ids, o.seed);
      }
      comm.barrier();
    }
    SemmConfig cfg = SemmConfig::by_name(o.config);
    Model model(cfg, o.seed);
    std::vector<Tensor> all_params;
    for (auto& sp : param_specs(cfg)) all_params.push_back(model.params().at(sp.name));
    comm.broadcast_tensors(all_params);  // rank 0's initial weights everywhere
    TrainerOptions topt;
    topt.freeze_tage = o.freeze_tage;
    topt.seed = o.seed;
    topt.lr = o.lr;
    if (n_chunks > 1) topt.chunk_pairs = chunk_pairs, topt.local_chunks = local;
    topt.comm = comm.distributed() ? &comm : nullptr;
    Trainer tr(model, topt);
    std::vector<std::unique_ptr<prep::FaceScapeDataset>> ds;
    auto make_datasets = [&]() {
      ds.clear();
      for (int c : local) {
        prep::DatasetOptions dopt;
        dopt.root = data;
        dopt.clean_list = o.clean_list;
        dopt.info_list = o.info_list;
        dopt.pairs_per_batch = chunk_pairs[size_t(c)];
        dopt.seed = n_chunks > 1 ? o.seed + 1000003ull * uint64_t(c + 1) : o.seed;
        dopt.shard_index = c, dopt.shard_count = n_chunks;  // disjoint shards
        ds.push_back(std::make_unique<prep::FaceScapeDataset>(dopt));
      }
    };
    make_datasets();
    const std::string latest = (fs::path(o.out) / "latest.safetensors").string();
    std::string layout;
    auto make_layout = [&] {
      layout.clear();
      for (int p : chunk_pairs) layout += (layout.empty() ? "" : ",") + std::to_string(p);
    };
    make_layout();
    const bool balancing = o.balance_auto && comm.distributed() && !o.resume;
    const long balance_after = 2;  // iterations measured with the initial split
    if (balancing) tr.set_measure(true);
    if (o.resume) {
      if (!fs::exists(latest)) throw std::runtime_error(latest + ": nothing to resume (no checkpoint)");
      auto meta = tr.load(latest);
      if (meta["seed"] != std::to_string(o.seed))
        throw std::runtime_error(latest + ": resume with the run's own --seed (" + meta["seed"] + ")");
      bool same_layout = meta["chunk_pairs"] == layout;
      for (size_t k = 0; k < local.size(); ++k) {
        auto it = meta.find("data_state." + std::to_string(local[k]));
        if (same_layout && it != meta.end()) ds[k]->set_rng_state(it->second);
      }
      if (!same_layout && root)
        std::fprintf(stderr, "semm train: the checkpoint was written with chunks %s, this run uses %s: weights, optimiser "
                             "and RNG resume exactly, the data samplers start afresh\n", meta["chunk_pairs"].c_str(), layout.c_str());
      if (root) std::fprintf(stderr, "semm train: resumed %s at iteration %ld\n", latest.c_str(), tr.calls() / 2);
    } else if (fs::exists(latest)) {
      throw std::runtime_error(latest + " exists: pass --resume to continue it, or choose another --out");
    }
    comm.barrier();
    std::unique_ptr<LossLog> log;
    std::vector<HeldOutSample> heldout;
    if (root) {
      write_file_atomic((fs::path(o.out) / "config.txt").string(),
                        describe_options(o, cfg, data) + "chunk_pairs " + layout + "\nranks " + std::to_string(comm.size()) + "\n");
      fs::create_directories(fs::path(o.out) / "samples");
      log = std::make_unique<LossLog>((fs::path(o.out) / "losses.csv").string(), tr.calls());
      if (!o.resume) {  // the DF clamp at initialisation (see df_in_range_fraction)
        std::vector<float> x;
        const size_t n = std::min<size_t>(4, ds[0]->size());
        for (size_t i = 0; i < n; ++i) {
          auto t = ds[0]->item(ds[0]->samples()[i].id, ds[0]->samples()[i].exp);
          x.insert(x.end(), t.begin(), t.end());
        }
        const double f = df_in_range_fraction(model, Tensor::from_host(x, {int64_t(n), 2, 256, 256}));
        std::fprintf(stderr, "semm train: at initialisation %.1f %% of the distance-field output lies inside its clamp "
                             "[-0.1, 0] (%zu training maps)%s\n", 100 * f, n,
                     f < 0.2 ? "; the rest passes no gradient to the DF losses, which may stay flat until the output "
                               "drifts into range (another --seed starts elsewhere)" : "");
      }
      if (o.synthetic_ids > 0 && o.heldout_ids > 0) {
        heldout = synthetic_heldout(o.heldout_ids, o.seed + 1000003);
        EvalResult e = evaluate(model, heldout);
        std::fprintf(stderr, "held-out synthetic (%d maps) before: reconstruction L1 (displacement) %.5f, line F1@1px %.3f\n",
                     e.n, e.l1_disp, e.f1_1px);
      }
    }
    auto checkpoint = [&](long iter) {
      std::string states;
      for (size_t k = 0; k < local.size(); ++k) states += std::to_string(local[k]) + "\n" + ds[k]->rng_state() + "\n\x1e";
      auto all = comm.gather_strings(states);
      if (o.check_consistency) {
        auto h = comm.allgather(double(parameter_hash(all_params) >> 11));
        for (double v : h)
          if (v != h[0]) throw std::runtime_error("rank parameters differ (consistency check failed) at iteration " + std::to_string(iter));
        if (root) std::fprintf(stderr, "\nsemm train: consistency check: %d rank(s) hold identical parameters\n", comm.size());
      }
      if (!root) return;
      std::map<std::string, std::string> meta = {{"iteration", std::to_string(iter)}, {"chunk_pairs", layout},
                                                 {"pairs_per_step", std::to_string(total_pairs)}, {"seed", std::to_string(o.seed)}};
      for (auto& s : all) {
        std::stringstream ss(s);
        for (std::string rec; std::getline(ss, rec, '\x1e');) {
          auto nl = rec.find('\n');
          if (nl == std::string::npos) continue;
          std::string c = rec.substr(0, nl), st = rec.substr(nl + 1);
          if (!st.empty() && st.back() == '\n') st.pop_back();
          meta["data_state." + c] = st;
        }
      }
      tr.save(latest, meta);
      log->plot((fs::path(o.out) / "loss_curve.png").string());
    };
    auto sheet = [&](long iter) {
      if (!root) return;
      HeldOutSample s;
      if (!heldout.empty()) s = heldout[1];
      else {
        auto x = ds[0]->item(ds[0]->samples()[0].id, ds[0]->samples()[0].exp);  // [x_s, x_d]
        s.x = cv::Mat(256, 256, CV_32F, x.data() + 65536).clone();
        s.lines = prep::read_line_map(ds[0]->samples()[0].line_path);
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
    ProgressBar bar(o.iters, iter, o.progress && root);
    auto t0 = std::chrono::steady_clock::now();
    int rc = 0;
    std::map<std::string, float> shown;
    double step_seconds = 0;
    while (iter < o.iters) {
      double minutes = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / 60;
      // every rank must agree to stop at the same iteration
      double stop = (g_signal || (o.stop_after >= 0 && iter - started >= o.stop_after)) ? 1 : 0;
      double timed = o.max_minutes > 0 && minutes >= o.max_minutes ? 1 : 0;
      if (comm.distributed()) {
        auto s1 = comm.allgather(stop), s2 = comm.allgather(timed);
        for (double v : s1) stop = std::max(stop, v);
        for (double v : s2) timed = std::max(timed, v);
      }
      if (stop > 0 || timed > 0) {
        bar.finish();
        checkpoint(iter);
        if (timed > 0 && stop == 0) {
          sheet(iter);
          if (root) std::fprintf(stderr, "semm train: time budget reached at iteration %ld; checkpoint %s\n", iter, latest.c_str());
          break;
        }
        if (root)
          std::fprintf(stderr, "semm train: interrupted at iteration %ld; checkpoint written to %s (resume with --resume)\n",
                       iter, latest.c_str());
        rc = 130;
        break;
      }
      if (const char* die = std::getenv("SEMM_TEST_DIE")) {  // testing: this rank dies abruptly here
        int r = -1;
        long at = -1;
        if (std::sscanf(die, "%d:%ld", &r, &at) == 2 && r == comm.rank() && at == iter) std::_Exit(9);
      }
      auto ts = std::chrono::steady_clock::now();
      for (int k = 0; k < 2; ++k) {  // one D step, then one G step, each on its own minibatch
        long call = tr.calls();
        std::vector<TrainBatch> chunks;
        for (auto& d : ds) chunks.push_back(upload(d->next_batch()));
        StepReport r = tr.step(chunks);
        if (root) log->add(call, iter, r.generator, r.losses);
        if (r.generator) shown = {{"G", r.losses["total"]}, {"L1d", r.losses["G_L1_dpmap"]}, {"FM", r.losses["G_FM"]}};
        else shown["D"] = r.losses["total"];
      }
      step_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count();
      ++iter;
      if (balancing && iter - started == balance_after) {
        // pairs proportional to each rank's measured speed (pairs per compute second), total kept
        double speed = double(chunk_pairs[size_t(comm.rank())]) / std::max(tr.compute_seconds(), 1e-9);
        auto speeds = comm.allgather(speed);
        double sum = 0;
        for (double v : speeds) sum += v;
        std::vector<int> next(size_t(comm.size()), 1);
        int left = total_pairs - comm.size();
        std::vector<std::pair<double, int>> frac;
        for (int r = 0; r < comm.size(); ++r) {
          double want = speeds[size_t(r)] / sum * total_pairs - 1.0;
          int whole = std::max(0, int(want));
          whole = std::min(whole, left);
          next[size_t(r)] += whole, left -= whole;
          frac.push_back({want - whole, r});
        }
        std::sort(frac.rbegin(), frac.rend());
        for (size_t k = 0; left > 0; k = (k + 1) % frac.size(), --left) next[size_t(frac[k].second)]++;
        chunk_pairs = next;
        tr.set_chunk_pairs(chunk_pairs);
        tr.set_measure(false);
        make_datasets();  // the samplers restart with the new batch sizes
        make_layout();
        if (root) std::fprintf(stderr, "\nsemm train: --balance auto: pairs per rank %s (measured over %ld iterations)\n",
                               layout.c_str(), balance_after);
      }
      bar.update(iter, shown);
      if (iter % o.checkpoint_every == 0 || iter == o.iters) checkpoint(iter);
      if (sample_every > 0 && (iter % sample_every == 0 || iter == o.iters)) sheet(iter);
    }
    bar.finish();
    std::signal(SIGINT, old_int);
    std::signal(SIGTERM, old_term);
    long done = iter - started;
    if (comm.distributed() && done > 0 && root)
      std::fprintf(stderr, "semm train: %d ranks, %.3f it/s, allreduce %.1f %% of the step time, %.2f MB reduced per iteration\n",
                   comm.size(), double(done) / step_seconds, 100.0 * comm.allreduce_seconds / step_seconds,
                   double(comm.bytes_reduced) / double(done) / 1e6);
    if (rc == 0 && root) {
      if (!heldout.empty()) {
        EvalResult e = evaluate(model, heldout);
        std::fprintf(stderr, "held-out synthetic (%d maps) after %ld iterations: reconstruction L1 (displacement) %.5f, line F1@1px %.3f\n",
                     e.n, iter, e.l1_disp, e.f1_1px);
      }
      const MemoryStats mem = Runtime::get().memory();
      std::fprintf(stderr, "semm train: done, %ld iterations (%.2f s per iteration, device memory peak %.2f GiB held, "
                   "%.2f GiB in live tensors); %s\n", iter, done > 0 ? step_seconds / double(done) : 0.0,
                   double(mem.peak_held) / double(1 << 30), double(mem.peak_in_use) / double(1 << 30), latest.c_str());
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
