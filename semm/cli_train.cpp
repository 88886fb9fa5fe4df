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

#include <opencv2/imgproc.hpp>

#include "preprocess/dataset.h"
#include "preprocess/map_io.h"
#include "semm/editing_job.h"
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

namespace {
const char* kDemoHelp =
    "usage: semm demo [--out DIR] [--minutes M] [--checkpoint CKPT] [--ids N] [--seed S] [--device SPEC]\n"
    "Generates a synthetic dataset, trains the tiny configuration for M minutes (default 3) with\n"
    "progress shown (skipped with --checkpoint), then reconstructs, expression-edits, age-edits and\n"
    "line-edits a held-out synthetic face, writing renders, sheets and animations into DIR\n"
    "(default ./semm_demo).\n";

// A stroke mask (255 = stroke) across the forehead of the 256^2 UV layout.
cv::Mat forehead_stroke() {
  cv::Mat m = cv::Mat::zeros(256, 256, CV_8UC1);
  cv::line(m, {80, 52}, {176, 48}, cv::Scalar(255), 2, cv::LINE_8);
  return m;
}
}  // namespace

int cmd_demo(int argc, char** argv) {
  std::string out = "semm_demo", checkpoint, device;
  double minutes = 3;
  int ids = 6;
  uint64_t seed = 0;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::printf("%s", kDemoHelp);
      return 0;
    } else if (a == "--out") out = arg_value(i, argc, argv);
    else if (a == "--minutes") minutes = std::stod(arg_value(i, argc, argv));
    else if (a == "--checkpoint") checkpoint = arg_value(i, argc, argv);
    else if (a == "--ids") ids = std::stoi(arg_value(i, argc, argv));
    else if (a == "--seed") seed = std::stoull(arg_value(i, argc, argv));
    else if (a == "--device") device = arg_value(i, argc, argv);
    else {
      std::fprintf(stderr, "semm demo: unknown option '%s' (see semm demo --help)\n", a.c_str());
      return 2;
    }
  }
  if (!checkpoint.empty() && !fs::exists(checkpoint)) {
    std::fprintf(stderr, "semm demo: %s: no such checkpoint\n", checkpoint.c_str());
    return 2;
  }
  if (!device.empty()) Runtime::init(device);
  fs::create_directories(out);
  if (checkpoint.empty()) {
    TrainRunOptions o;
    o.synthetic_ids = ids;
    o.out = (fs::path(out) / "training").string();
    o.config = "tiny";
    o.iters = 1000000;
    o.max_minutes = minutes;
    o.pairs = 2;
    o.seed = seed;
    o.checkpoint_every = 20;
    o.heldout_ids = 1;
    o.resume = fs::exists(fs::path(o.out) / "latest.safetensors");
    std::printf("semm demo: training the tiny configuration for %.1f minutes on %d synthetic identities\n", minutes, ids);
    std::fflush(stdout);
    int rc = run_training(o);
    if (rc != 0) return rc;
    checkpoint = (fs::path(o.out) / "latest.safetensors").string();
  }
  // a held-out synthetic face (an identity the training set does not contain)
  auto who = prep::synthetic_identity(0, seed + 7777);
  auto face = prep::make_synthetic_map(who, 0);
  std::string input = (fs::path(out) / "input.png").string(), lines = (fs::path(out) / "input_lines.png").string();
  std::string stroke = (fs::path(out) / "stroke.png").string();
  prep::write_dpmap(input, face.x);
  prep::write_line_map(lines, face.lines);
  prep::write_line_map(stroke, forehead_stroke());
  edit::ModelOptions mo;
  mo.checkpoint = checkpoint;
  Model model = edit::load_model(mo);
  auto job = [&](edit::Command c, const std::string& output) {
    edit::Job j;
    j.command = c;
    j.input = input;
    j.output = (fs::path(out) / output).string();
    j.in.lines = lines;
    j.model = mo;
    j.render = true;
    j.sheet = true;
    return j;
  };
  std::vector<std::string> written;
  auto run = [&](const edit::Job& j) {
    auto f = edit::run_job(j, &model);
    written.insert(written.end(), f.begin(), f.end());
  };
  run(job(edit::Command::Reconstruct, "reconstruction.png"));
  edit::Job smile = job(edit::Command::EditExpression, "smile.png");
  smile.edit.expression = "2_smile";
  run(smile);
  edit::Job all = job(edit::Command::EditExpression, "expressions");
  all.all_expressions = true;
  run(all);
  edit::Job old_age = job(edit::Command::EditAge, "age_65.png");
  old_age.edit.age_years = 65;
  run(old_age);
  edit::Job prog = job(edit::Command::AgeProgression, "age_progression");
  prog.frames = 12;
  run(prog);
  edit::Job inter = job(edit::Command::Interpolate, "to_brow_raiser");
  inter.edit.expression = "19_brow_raiser";
  inter.frames = 12;
  run(inter);
  edit::Job drawn = job(edit::Command::EditLines, "drawn_line.png");
  drawn.draw = stroke;
  run(drawn);
  std::printf("semm demo: %zu files in %s\n", written.size(), fs::absolute(out).string().c_str());
  for (const auto& f : written)
    if (f.find("sheet") != std::string::npos || f.find(".gif") != std::string::npos) std::printf("  %s\n", f.c_str());
  return 0;
}

}  // namespace semm::cli
