// The SEMM training loop (spec §1.4-§1.5, §8): alternating D and G steps on fresh minibatches,
// lazy R1 every 16 D steps, two Adam optimisers, checkpoints that resume bit-exactly.
#pragma once
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "host/optim.h"
#include "semm/losses.h"

namespace semm {

class Comm;

struct TrainerOptions {
  bool freeze_tage = false;  // true reproduces the original trainer (T_age never stepped)
  float lr = 0.002f;
  int r1_every = 16;
  float r1_weight = 16.f;  // the lazy-R1 scale (= r1_every in the original)
  uint64_t seed = 0;
  // Data parallelism: the global batch is split into chunks of whole pairs (one per rank, as the
  // original's DataParallel split it per GPU); every chunk's losses follow the per-chunk
  // semantics and its gradient is weighted by its share of the pairs. A process computes
  // local_chunks (default: all of them) and, with a Comm, sums the weighted gradients over ranks.
  std::vector<int> chunk_pairs;   // empty: one chunk, the whole batch
  std::vector<int> local_chunks;  // empty: every chunk
  Comm* comm = nullptr;
};

struct StepReport {
  bool generator = false;  // false: a D step
  bool r1 = false;
  std::map<std::string, float> losses;  // means of every term (+ "total", "D_R1" / "r1_total" on R1 steps)
  float grad_sq = 0;                    // squared norm of the step's gradients (finiteness check)
};

class Trainer {
 public:
  Trainer(Model& model, const TrainerOptions& opt);

  // One call of the original loop: even calls are D steps (+ R1 on every 16th), odd calls G steps.
  // `chunks` are this process's local chunks, in the order of local_chunks.
  StepReport step(const std::vector<TrainBatch>& chunks);
  StepReport step(const TrainBatch& batch) { return step(std::vector<TrainBatch>{batch}); }
  const std::vector<int>& local_chunks() const { return local_; }
  const std::vector<int>& chunk_pairs() const { return chunk_pairs_; }
  // Re-sizes the chunks (same number, e.g. after measuring the ranks' speeds).
  void set_chunk_pairs(const std::vector<int>& pairs);
  // When on, every step waits for its local computation and records how long it took
  // (before the allreduce): the measurement behind --balance auto.
  void set_measure(bool on) { measure_ = on; }
  double compute_seconds() const { return compute_seconds_; }
  long calls() const { return calls_; }
  long d_steps() const { return d_steps_; }

  // Checkpoint = weights + both Adam states + RNG + counters (+ caller metadata, e.g. the data
  // sampler's state), written atomically.
  void save(const std::string& path, const std::map<std::string, std::string>& meta = {}) const;
  // Restores everything save() wrote; returns the caller metadata.
  std::map<std::string, std::string> load(const std::string& path);

  Rng& rng() { return rng_; }
  Adam& optimizer_g() { return opt_g_; }
  Adam& optimizer_d() { return opt_d_; }
  const std::vector<std::string>& g_names() const { return g_names_; }

 private:
  // One chunk's gradients w.r.t. the step's parameters (its loss values into the map).
  using ChunkLoss =
      std::function<std::vector<Tensor>(const TrainBatch&, const std::vector<float>& ages, std::map<std::string, float>&)>;
  // Runs `loss` on every local chunk, sums the weighted gradients (and over ranks), applies them.
  void run_chunks(const std::vector<TrainBatch>& chunks, Adam& opt, const std::vector<Tensor>& params, bool draw_ages,
                  const ChunkLoss& loss, StepReport& r);

  Model& m_;
  TrainerOptions opt_;
  Rng rng_;                      // global stream: target ages (the same on every rank)
  std::vector<Rng> noise_rng_;   // one stream per chunk: noise maps
  std::vector<int> chunk_pairs_, local_;
  int total_pairs_ = 0;
  bool measure_ = false;
  double compute_seconds_ = 0;
  Adam opt_g_, opt_d_;
  std::vector<Tensor> g_params_, d_params_;
  std::vector<std::string> g_names_, d_names_;
  long calls_ = 0, d_steps_ = 0;
};

// Thrown when a loss or gradient is NaN / Inf; the step's update is not applied.
struct NonFiniteError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace semm
