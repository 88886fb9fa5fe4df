// `semm reconstruct | edit-expression | interpolate | animate | edit-age | age-progression |
// edit-lines | render | displace-mesh`: argv -> semm::edit::Job (semm/editing_job.h) -> run_job.
#include <opencv2/imgcodecs.hpp>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "host/runtime.h"
#include "preprocess/fs_util.h"
#include "preprocess/map_io.h"
#include "semm/cli.h"
#include "semm/cli_args.h"
#include "semm/editing_job.h"
#include "semm/editing_output.h"
#include "semm/mesh.h"
#include "semm/render.h"

namespace semm::cli {
namespace {

using edit::Command;

const char* kCommon =
    "  -o PATH               output: a .png (16-bit) or .exr file; a folder for sequences\n"
    "  --checkpoint FILE     semm safetensors checkpoint (required)\n"
    "  --lines FILE          8-bit line map (255 = line) instead of extracting one from the map\n"
    "  --mask auto|none|FILE face mask (front_mask_inverted.png, 255 = face) applied before line extraction.\n"
    "                        auto (default): $SEMM_PREDEF, ./predef or ../shared/data/predef when found, but\n"
    "                        never together with --lines (the training pipeline: a given line map belongs to\n"
    "                        the unmasked map, which is how the golden fixtures were made)\n"
    "  --noise FILE          fixed noise maps of G (safetensors, names G.<module>.noise)\n"
    "  --noise-seed N        otherwise fixed noise maps from this seed (default 0): reruns are bit-identical\n"
    "  --device SPEC         OpenCL device: <platform>:<device>, cpu, gpu or a name substring\n"
    "  --to NAME             key expression (1_neutral ... 20_brow_lower)\n"
    "  --weights FILE        29 (model) or 51 (FaceScape) expression weights, whitespace / comma separated\n"
    "  --age YEARS           age edit, 16..68; composes with --to / --weights (expression first, then age)\n"
    "  --png-encoding exact|original  16-bit PNG code of x: exact = round(x*32768+32768), the inverse of\n"
    "                        the reader (default); original = uint16((x+1)*0.5*65535) (dpmap_normalize)\n"
    "  --render              also a shaded PNG of every output (<name>_render.png)\n"
    "  --strength S          shading: displacement exaggeration (default 4, the original's Blender scale)\n"
    "  --sheet               one comparison PNG: input | reconstruction | result(s)\n"
    "  EXR outputs hold Y = x*0.914 (physical) and DF = the distance channel (-0.1 = line .. 0).\n";
const char* kSequence =
    "  --format png|exr|both frame files (default png)\n"
    "  --video FILE|none     animation of the shaded frames: .gif (default <folder>/sequence.gif), .avi\n"
    "                        (MJPG) or .mp4 (mp4v, when this OpenCV can)\n"
    "  --fps F               animation rate (default 15; animate: 30)\n";

struct Spec {
  const char* name;
  Command cmd;
  const char* usage;
  const char* extra;  // command-specific options
  std::set<std::string> options;
};

const std::set<std::string> kBaseOpts = {"-o", "--checkpoint", "--lines", "--mask", "--noise", "--noise-seed",
                                         "--device", "--png-encoding", "--render", "--strength", "--sheet"};
const std::set<std::string> kSeqOpts = {"--format", "--video", "--fps"};

std::set<std::string> opts(std::initializer_list<const char*> more, bool seq = false) {
  std::set<std::string> s = kBaseOpts;
  for (auto m : more) s.insert(m);
  if (seq) s.insert(kSeqOpts.begin(), kSeqOpts.end());
  return s;
}

const Spec& spec_of(Command c) {
  static const std::vector<Spec> specs = {
      {"reconstruct", Command::Reconstruct, "semm reconstruct MAP -o OUT.png|OUT.exr --checkpoint CKPT [options]",
       "  Writes G(E(x)) and <stem>_lines.png, the lines extracted from the reconstruction.\n",
       opts({"--to", "--weights", "--age"})},
      {"edit-expression", Command::EditExpression,
       "semm edit-expression MAP -o OUT.png|OUT.exr --checkpoint CKPT (--to NAME | --weights FILE | --all) [options]",
       "  --all                 the 20 key expressions into the folder -o (<name>.png)\n",
       opts({"--to", "--weights", "--age", "--all"}, true)},
      {"interpolate", Command::Interpolate,
       "semm interpolate MAP -o FOLDER --checkpoint CKPT (--to NAME | --weights FILE) [--frames N] [options]",
       "  --frames N            frames from the input (0) to the target expression (N-1), default 30\n",
       opts({"--to", "--weights", "--age", "--frames"}, true)},
      {"animate", Command::Animate, "semm animate MAP -o FOLDER --checkpoint CKPT --clip CLIP.txt [options]",
       "  --clip FILE           FaceScape blendshape clip (per line: ... C 51 w0 .. w50 ...)\n"
       "  --no-fs-pro           skip the use_fs_pro tweaks (w[2:4] /= 10; w[30,31,34,35,19] *= 0.8)\n"
       "  --max-frames N        keep N frames (default: clips 1/2/3.txt keep 420/270/240 as the original, others all)\n",
       opts({"--clip", "--no-fs-pro", "--max-frames", "--age"}, true)},
      {"edit-age", Command::EditAge, "semm edit-age MAP -o OUT.png|OUT.exr --checkpoint CKPT --age YEARS [options]", "",
       opts({"--to", "--weights", "--age"})},
      {"age-progression", Command::AgeProgression,
       "semm age-progression MAP -o FOLDER --checkpoint CKPT [--frames N] [options]",
       "  --frames N            frames from 16 (0) to 68 years (N-1), default 30\n",
       opts({"--to", "--weights", "--frames"}, true)},
      {"edit-lines", Command::EditLines,
       "semm edit-lines MAP -o OUT.png|OUT.exr --checkpoint CKPT [--draw DRAW.png] [--erase ERASE.png] [options]",
       "  --draw FILE           8-bit 256x256 mask: non-zero pixels are added to the line map\n"
       "  --erase FILE          8-bit 256x256 mask: non-zero pixels are removed (erase wins)\n"
       "  The edited line map's distance field and the ORIGINAL displacement go through E and G (spec 11.8);\n"
       "  <stem>_lines.png is the edited line map.\n",
       opts({"--draw", "--erase", "--to", "--weights", "--age"})},
  };
  for (const auto& s : specs)
    if (s.cmd == c) return s;
  throw std::logic_error("no spec");
}

void print_help(const Spec& s) {
  std::printf("usage: %s\n\n%soptions:\n", s.usage, s.extra);
  std::istringstream common(kCommon);
  bool shown = true;  // continuation lines follow their option
  for (std::string line; std::getline(common, line);) {
    if (line.size() > 2 && line[2] == '-') shown = s.options.count(line.substr(2, line.find_first_of(" \t", 2) - 2)) > 0;
    else if (line.rfind("  EXR", 0) == 0) shown = true;
    if (shown) std::printf("%s\n", line.c_str());
  }
  if (s.options.count("--video")) std::printf("%s", kSequence);
}

std::vector<float> read_weights_file(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot open expression weights");
  std::vector<float> w;
  std::string tok;
  while (f >> tok) {
    for (char& c : tok)
      if (c == ',' || c == ';') c = ' ';
    std::istringstream t(tok);
    for (std::string v; t >> v;) {
      size_t used = 0;
      float x = 0;
      try {
        x = std::stof(v, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != v.size()) throw std::runtime_error(path + ": bad weight '" + v + "'");
      w.push_back(x);
    }
  }
  if (w.size() != 29 && w.size() != 51)
    throw std::runtime_error(path + ": expected 29 (model) or 51 (FaceScape) weights, got " + std::to_string(w.size()));
  return w;
}

// Parses argv (argv[0] = command name) into a job; the device spec is returned separately.
edit::Job parse_job(const Spec& s, int argc, char** argv, std::string& device) {
  edit::Job j;
  j.command = s.cmd;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.size() > 1 && a[0] == '-' && !(a.size() > 1 && (std::isdigit(static_cast<unsigned char>(a[1])) || a[1] == '.'))) {
      if (!s.options.count(a)) throw std::invalid_argument("unknown option " + a + " (see semm " + s.name + " --help)");
      auto value = [&]() -> std::string {
        if (i + 1 >= argc) throw std::invalid_argument("missing value after " + a);
        return argv[++i];
      };
      if (a == "-o") j.output = value();
      else if (a == "--checkpoint") j.model.checkpoint = value();
      else if (a == "--lines") j.in.lines = value();
      else if (a == "--mask") j.in.mask = value();
      else if (a == "--noise") j.model.noise = value();
      else if (a == "--noise-seed") j.model.noise_seed = uint64_t(parse_int(a, value(), 0, 1L << 62));
      else if (a == "--device") device = value();
      else if (a == "--to") j.edit.expression = value();
      else if (a == "--weights") j.edit.weights = read_weights_file(value());
      else if (a == "--age") j.edit.age_years = float(parse_double(a, value()));
      else if (a == "--all") j.all_expressions = true;
      else if (a == "--frames") j.frames = int(parse_int(a, value(), 2, 100000));
      else if (a == "--clip") j.clip = value();
      else if (a == "--no-fs-pro") j.fs_pro = false;
      else if (a == "--max-frames") j.max_frames = int(parse_int(a, value(), 1, 10000000));
      else if (a == "--draw") j.draw = value();
      else if (a == "--erase") j.erase = value();
      else if (a == "--render") j.render = true;
      else if (a == "--sheet") j.sheet = true;
      else if (a == "--strength") j.render_options.strength = float(parse_double(a, value()));
      else if (a == "--video") j.video = value();
      else if (a == "--fps") j.fps = parse_double(a, value());
      else if (a == "--png-encoding") {
        const std::string v = value();
        if (v == "exact") j.encoding = prep::DpmapEncoding::Exact;
        else if (v == "original") j.encoding = prep::DpmapEncoding::Original;
        else throw std::invalid_argument("--png-encoding expects exact or original, got '" + v + "'");
      } else if (a == "--format") {
        const std::string v = value();
        if (v == "png") j.formats = {".png"};
        else if (v == "exr") j.formats = {".exr"};
        else if (v == "both") j.formats = {".png", ".exr"};
        else throw std::invalid_argument("--format expects png, exr or both, got '" + v + "'");
      }
    } else if (j.input.empty()) {
      j.input = a;
    } else {
      throw std::invalid_argument("unexpected argument '" + a + "'");
    }
  }
  if (j.edit.has_age() && (j.edit.age_years < 16.f || j.edit.age_years > 68.f))
    throw std::invalid_argument("--age " + std::to_string(int(j.edit.age_years)) + " is outside the trained range 16..68 years");
  if (!j.edit.expression.empty() && !j.edit.weights.empty()) throw std::invalid_argument("give --to or --weights, not both");
  return j;
}

int run(Command c, int argc, char** argv) {
  const Spec& s = spec_of(c);
  if (wants_help(argc, argv)) return print_help(s), 0;
  try {
    std::string device;
    edit::Job j = parse_job(s, argc, argv, device);
    edit::validate(j);  // before any OpenCL work: bad input fails fast, with nothing written
    if (!device.empty()) Runtime::init(device);
    const auto files = edit::run_job(j);
    if (!std::getenv("SEMM_QUIET")) std::fprintf(stderr, "semm %s: wrote %zu files\n", s.name, files.size());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "semm %s: %s\n", s.name, e.what());
    return 1;
  }
}

}  // namespace

int cmd_reconstruct(int argc, char** argv) { return run(Command::Reconstruct, argc, argv); }
int cmd_edit_expression(int argc, char** argv) { return run(Command::EditExpression, argc, argv); }
int cmd_interpolate(int argc, char** argv) { return run(Command::Interpolate, argc, argv); }
int cmd_animate(int argc, char** argv) { return run(Command::Animate, argc, argv); }
int cmd_edit_age(int argc, char** argv) { return run(Command::EditAge, argc, argv); }
int cmd_age_progression(int argc, char** argv) { return run(Command::AgeProgression, argc, argv); }
int cmd_edit_lines(int argc, char** argv) { return run(Command::EditLines, argc, argv); }

}  // namespace semm::cli
