// A whole training run as `semm train` and `semm demo` drive it.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace semm {

struct TrainRunOptions {
  std::string data, clean_list, info_list, out, device;
  int synthetic_ids = 0;
  std::string config = "tiny";
  long iters = 1000;
  int pairs = 2;
  uint64_t seed = 0;
  long checkpoint_every = 100, sample_every = 0;
  bool resume = false, freeze_tage = false, progress = true;
  float lr = 0.002f;
  long stop_after = -1;  // stop (as on SIGINT) after this many iterations of this invocation
  double max_minutes = 0;  // stop (with a checkpoint) after this much time; 0 = no limit
  int heldout_ids = 2;     // synthetic runs: identities (other seed) for the before/after evaluation
  // data parallelism (spec: one chunk of pairs per rank; see Trainer)
  std::vector<int> chunks;          // single process: pairs of each chunk, computed in turn
  std::vector<int> pairs_per_rank;  // under mpirun: pairs of each rank (default: --batch each)
  bool balance_auto = false;        // under mpirun: size the ranks' pairs to their measured speed
  bool check_consistency = false;   // compare a hash of all parameters across ranks at checkpoints
};

// Returns the process exit code: 0 done, 130 interrupted (checkpoint written), 3 non-finite
// values (the last good checkpoint is kept), 1 other errors (message on stderr).
int run_training(const TrainRunOptions& o);

}  // namespace semm
