// FaceScape detail dataset: file layout, split, clean list, pair sampling, flips, labels and
// minibatches (spec §9.1–§9.6, §8.1), with a distance-field cache and a prefetching thread.
//
// Layout: <root>/<id>/dpmap/<k>_<name>.png (16-bit) and <root>/<id>/mask_simp_v6/<k>_<name>.png.
// All randomness comes from one std::mt19937_64 seeded in the constructor; batches are produced
// in a fixed order by a single producer thread, so they do not depend on timing, and
// rng_state()/set_rng_state() resume exactly.
#pragma once

#include "preprocess/expressions.h"

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

namespace semm::prep {

enum class Split { Train, Test, All };

struct DatasetOptions {
  std::string root;
  std::string clean_list;   // optional predef/clean_data.txt ("id exp" lines)
  std::string info_list;    // optional age list; "" -> <root>/info_list.txt when present
  std::string line_dir = "mask_simp_v6";
  Split split = Split::Train;  // Train: id % 10 != 0; Test: id % 10 == 0 (spec §9.2)
  int pairs_per_batch = 16;    // P; a batch has 2P maps
  bool flip = true;            // p = 0.5 horizontal flip, train split only (§9.3)
  uint64_t seed = 0;
  int prefetch = 2;            // batches queued ahead by the background thread (0 = none)
  size_t cache_limit_mb = 2048;  // decoded-item cache; items beyond it are re-read
  int shard_index = 0, shard_count = 1;  // keep samples i with i % shard_count == shard_index
};

struct Sample {
  std::string id, exp;  // exp = "<k>_<name>"
  std::string dpmap_path, line_path;
};

constexpr int kItemFloats = 2 * 256 * 256;

struct Batch {
  int pairs = 0;
  std::vector<float> real;       // (2P, 2, 256, 256): interleave(A, B); ch0 x_s, ch1 x_d
  std::vector<float> real_swap;  // (2P, 2, 256, 256): interleave(B id + A exp, A id + B exp)
  std::vector<float> label;      // (2P, 30): 29 blendshape weights + normalised age
  std::vector<std::string> ids, exps;            // per row of real (after flips)
  std::vector<std::string> swap_ids, swap_exps;  // per row of real_swap
  std::vector<uint8_t> flipped;                  // per pair
  std::string rng_state_after;                   // dataset state right after this batch
};

// Natural ("natsorted") string order: digit runs compare as numbers.
bool natural_less(const std::string& a, const std::string& b);

class FaceScapeDataset {
 public:
  // Scans the folder; throws naming the path for a missing root, a line map without its
  // displacement map (or the reverse), a file name that is not a FaceScape expression, an
  // unreadable clean list or age list, or an empty selection.
  explicit FaceScapeDataset(DatasetOptions opt);
  ~FaceScapeDataset();
  FaceScapeDataset(const FaceScapeDataset&) = delete;
  FaceScapeDataset& operator=(const FaceScapeDataset&) = delete;

  size_t size() const { return samples_.size(); }
  const std::vector<Sample>& samples() const { return samples_; }
  const DatasetOptions& options() const { return opt_; }
  const AgeTable& ages() const { return ages_; }

  // (2, 256, 256) tensor [x_s, x_d] of one id / expression, from the cache when present.
  // Throws naming the path for missing or corrupt files.
  std::vector<float> item(const std::string& id, const std::string& exp);
  // Paths of an (id, exp) pair in this dataset's layout (exists or not).
  std::string dpmap_path(const std::string& id, const std::string& exp) const;
  std::string line_path(const std::string& id, const std::string& exp) const;

  // The next batch (deterministic given the seed). Uses the prefetch thread when enabled.
  Batch next_batch();

  // Sampler state after the last batch returned by next_batch(): text, portable.
  std::string rng_state() const;
  // Restores a state from rng_state() / Batch::rng_state_after; queued batches are discarded.
  void set_rng_state(const std::string& state);

  // Cache statistics.
  size_t cached_items() const;

 private:
  struct SamplerState {
    std::mt19937_64 rng;
    uint64_t epoch_seed = 0;
    size_t cursor = 0;  // position in the epoch permutation
    std::vector<uint32_t> perm;
  };
  Batch make_batch(SamplerState& s);
  size_t next_index(SamplerState& s);
  static std::string serialize(const SamplerState& s);
  static SamplerState deserialize(const std::string& text, size_t n);
  void start_producer();
  void stop_producer();
  static void flip_item(std::vector<float>& t);

  DatasetOptions opt_;
  std::vector<Sample> samples_;
  AgeTable ages_;

  mutable std::mutex cache_mu_;
  std::unordered_map<std::string, std::shared_ptr<const std::vector<float>>> cache_;
  size_t cache_bytes_ = 0;

  SamplerState consumer_state_;  // state after the last delivered batch
  SamplerState producer_state_;  // state of the producer (ahead by the queued batches)

  std::mutex q_mu_;
  std::condition_variable q_cv_;
  std::deque<Batch> queue_;
  std::string producer_error_;
  bool stop_ = false;
  std::thread producer_;
};

}  // namespace semm::prep
