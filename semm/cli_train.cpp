// `semm train`: argument parsing, the training loop with progress, CSV, loss curves, sample
// sheets, checkpoints (periodic, on SIGINT / SIGTERM, at the end) and exact resume.
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "preprocess/dataset.h"
#include "preprocess/synthetic.h"
#include "semm/cli.h"
#include "semm/train_eval.h"
#include "semm/train_log.h"
#include "semm/trainer.h"
#include "semm/train_run.h"

namespace semm::cli {

namespace fs = std::filesystem;

namespace {
const char* kTrainHelp =
    "usage: semm train (--data DIR | --synthetic N_IDS) --out RUN_DIR [options]\n"
    "  --data DIR            FaceScape layout: DIR/<id>/dpmap/<k>_<name>.png + DIR/<id>/mask_simp_v6/...\n"
    "  --synthetic N         generate N synthetic identities x 20 expressions into RUN_DIR/synthetic\n"
    "  --clean-list FILE     keep only the (id, expression) pairs listed (predef/clean_data.txt)\n"
    "  --info-list FILE      ages ('id gender age'); default DIR/info_list.txt\n"
    "  --config NAME         paper | small | tiny (default tiny)\n"
    "  --iters N             iterations, each one D step + one G step (default 1000)\n"
    "  --batch P             pairs per step (2P maps; default 2)\n"
    "  --seed S              seed of weights, data order, noise and target ages (default 0)\n"
    "  --checkpoint-every K  iterations between checkpoints (default 100)\n"
    "  --sample-every K      iterations between sample sheets (default = checkpoint-every)\n"
    "  --resume              continue RUN_DIR/latest.safetensors exactly\n"
    "  --freeze-tage         never step T_age (reproduces the original trainer)\n"
    "  --no-progress         no progress bar\n"
    "  --device SPEC         OpenCL device (<platform>:<device>, gpu, cpu or a name substring);\n"
    "                        a comma list gives one per rank (indexed by the node-local rank)\n"
    "  --minutes M           stop with a checkpoint after M minutes\n"
    "  --lr LR               Adam learning rate of both optimisers (default 0.002, the paper's)\n"
    "data parallelism (mpirun -np R semm train ...: one rank per device, rank 0 writes):\n"
    "  --pairs-per-rank LIST pairs of each rank's chunk, e.g. 4,1,1 (default --batch each)\n"
    "  --balance auto        size the chunks to each rank's measured speed (first iterations)\n"
    "  --chunks LIST         one process computing the same chunks in turn (equals an R-rank run)\n"
    "  --check-consistency   compare a hash of all parameters across ranks at every checkpoint\n"
    "Writes RUN_DIR/latest.safetensors, losses.csv, loss_curve.png, samples/iter_*.png, config.txt.\n";

std::vector<int> int_list(const std::string& s) {
  std::vector<int> v;
  std::stringstream ss(s);
  for (std::string t; std::getline(ss, t, ',');) {
    int x = std::stoi(t);
    if (x < 1) throw std::invalid_argument("pair counts must be >= 1, got '" + s + "'");
    v.push_back(x);
  }
  return v;
}

std::string arg_value(int& i, int argc, char** argv) {
  if (i + 1 >= argc) throw std::invalid_argument(std::string("missing value after ") + argv[i]);
  return argv[++i];
}
}  // namespace

int cmd_train(int argc, char** argv) {
  TrainRunOptions o;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::printf("%s", kTrainHelp);
      return 0;
    } else if (a == "--data") o.data = arg_value(i, argc, argv);
    else if (a == "--synthetic") o.synthetic_ids = std::stoi(arg_value(i, argc, argv));
    else if (a == "--clean-list") o.clean_list = arg_value(i, argc, argv);
    else if (a == "--info-list") o.info_list = arg_value(i, argc, argv);
    else if (a == "--config") o.config = arg_value(i, argc, argv);
    else if (a == "--out") o.out = arg_value(i, argc, argv);
    else if (a == "--iters") o.iters = std::stol(arg_value(i, argc, argv));
    else if (a == "--batch") o.pairs = std::stoi(arg_value(i, argc, argv));
    else if (a == "--seed") o.seed = std::stoull(arg_value(i, argc, argv));
    else if (a == "--checkpoint-every") o.checkpoint_every = std::stol(arg_value(i, argc, argv));
    else if (a == "--sample-every") o.sample_every = std::stol(arg_value(i, argc, argv));
    else if (a == "--resume") o.resume = true;
    else if (a == "--freeze-tage") o.freeze_tage = true;
    else if (a == "--no-progress") o.progress = false;
    else if (a == "--device") o.device = arg_value(i, argc, argv);
    else if (a == "--lr") o.lr = std::stof(arg_value(i, argc, argv));
    else if (a == "--minutes") o.max_minutes = std::stod(arg_value(i, argc, argv));
    else if (a == "--pairs-per-rank") o.pairs_per_rank = int_list(arg_value(i, argc, argv));
    else if (a == "--chunks") o.chunks = int_list(arg_value(i, argc, argv));
    else if (a == "--check-consistency") o.check_consistency = true;
    else if (a == "--balance") {
      if (arg_value(i, argc, argv) != "auto") throw std::invalid_argument("--balance takes 'auto'");
      o.balance_auto = true;
    } else if (a == "--stop-after") o.stop_after = std::stol(arg_value(i, argc, argv));  // testing: simulate an interruption
    else {
      std::fprintf(stderr, "semm train: unknown option '%s' (see semm train --help)\n", a.c_str());
      return 2;
    }
  }
  if (o.out.empty() || (o.data.empty() == (o.synthetic_ids <= 0))) {
    std::fprintf(stderr, "semm train: need --out and exactly one of --data / --synthetic (see semm train --help)\n");
    return 2;
  }
  return run_training(o);
}

int cmd_demo(int, char**) {
  std::fprintf(stderr, "semm demo: not available in this build yet\n");
  return 1;
}

}  // namespace semm::cli
