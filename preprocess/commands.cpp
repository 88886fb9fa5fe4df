#include "preprocess/commands.h"

#include "preprocess/distance_field.h"
#include "preprocess/filter.h"
#include "preprocess/fs_util.h"
#include "preprocess/line_extract.h"
#include "preprocess/map_io.h"
#include "preprocess/synthetic.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <unistd.h>
#include <vector>

namespace fs = std::filesystem;

namespace semm::prep {
namespace {

bool wants_help(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") return true;
  }
  return false;
}

int usage_error(const char* usage, const std::string& what) {
  std::fprintf(stderr, "%s\nusage: %s\n", what.c_str(), usage);
  return 2;
}

// Runs body, turning exceptions into one stderr line.
template <class F>
int guarded(const char* cmd, F&& body) {
  try {
    return body();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "semm %s: %s\n", cmd, e.what());
    return 1;
  }
}

// Default face mask: $SEMM_PREDEF/front_mask_inverted.png, else ../shared/data/predef/.
std::string default_face_mask() {
  if (const char* p = std::getenv("SEMM_PREDEF")) return (fs::path(p) / "front_mask_inverted.png").string();
  return "../shared/data/predef/front_mask_inverted.png";
}

}  // namespace

int cmd_convert(int argc, char** argv) {
  const char* usage = "semm convert <in.png|in.exr> <out.png|out.exr>\n"
                      "  16-bit PNG (32768 = 0, x = (v-32768)/32768) <-> float EXR channel Y (x*0.914); lossless";
  if (wants_help(argc, argv)) return std::printf("usage: %s\n", usage), 0;
  if (argc != 3) return usage_error(usage, "semm convert: expected an input and an output file");
  return guarded("convert", [&] {
    convert_map(argv[1], argv[2]);
    return 0;
  });
}

int cmd_extract_lines(int argc, char** argv) {
  const char* usage = "semm extract-lines <displacement.png|.exr> <lines.png> [--mask-face[=MASK]]\n"
                      "  classical wrinkle-line extraction (0/255 line map); --mask-face zeroes the displacement\n"
                      "  outside the face first (MASK default: $SEMM_PREDEF or ../shared/data/predef/front_mask_inverted.png)";
  if (wants_help(argc, argv)) return std::printf("usage: %s\n", usage), 0;
  std::vector<std::string> pos;
  std::string mask;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--mask-face") mask = default_face_mask();
    else if (a.rfind("--mask-face=", 0) == 0) mask = a.substr(12);
    else if (a.rfind("--", 0) == 0) return usage_error(usage, "semm extract-lines: unknown option " + a);
    else pos.push_back(a);
  }
  if (pos.size() != 2) return usage_error(usage, "semm extract-lines: expected an input map and an output line map");
  return guarded("extract-lines", [&] {
    if (file_extension(pos[1]) != ".png") throw std::runtime_error(pos[1] + ": line maps are written as .png");
    cv::Mat x = read_dpmap(pos[0], 0);
    if (!mask.empty()) apply_face_mask(x, load_face_mask(mask, x.size()));
    write_line_map(pos[1], extract_lines(x));
    return 0;
  });
}

int cmd_distance_field(int argc, char** argv) {
  const char* usage = "semm distance-field <lines.png> <df.exr|df.png>\n"
                      "  truncated distance field t = min(d/H, 0.05)/0.05 in [0,1] (spec 9.5); the network input is (t-1)/10.\n"
                      "  EXR: float channel Y; PNG: 16-bit round(t*65535)";
  if (wants_help(argc, argv)) return std::printf("usage: %s\n", usage), 0;
  if (argc != 3) return usage_error(usage, "semm distance-field: expected a line map and an output file");
  return guarded("distance-field", [&] {
    const std::string out = argv[2], e = file_extension(out);
    if (e != ".exr" && e != ".png") throw std::runtime_error(out + ": unknown extension '" + e + "' (expected .exr or .png)");
    const cv::Mat t = truncated_distance(read_line_map(argv[1]), 0);
    if (e == ".exr") {
      write_exr_channel(out, t, "Y");
    } else {
      cv::Mat v;
      t.convertTo(v, CV_16U, 65535.0);  // saturating, rounds to nearest
      write_dpmap_png_u16(out, v);
    }
    return 0;
  });
}

int cmd_make_synthetic(int argc, char** argv) {
  const char* usage = "semm make-synthetic <out_dir> [--ids N] [--seed S]\n"
                      "  writes N (default 8) synthetic identities x 20 expressions in the FaceScape layout";
  if (wants_help(argc, argv)) return std::printf("usage: %s\n", usage), 0;
  std::string out;
  long ids = 8;
  unsigned long long seed = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* name) -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(std::string("missing value after ") + name);
      return argv[++i];
    };
    try {
      if (a == "--ids") {
        const std::string v = value("--ids");
        size_t used = 0;
        try {
          ids = std::stol(v, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (used != v.size() || ids <= 0 || ids > 100000)
          throw std::invalid_argument("--ids must be a positive integer, got '" + v + "'");
      } else if (a == "--seed") {
        const std::string v = value("--seed");
        size_t used = 0;
        try {
          seed = std::stoull(v, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (used != v.size() || v[0] == '-')
          throw std::invalid_argument("--seed must be a non-negative integer, got '" + v + "'");
      } else if (a.rfind("--", 0) == 0) {
        throw std::invalid_argument("unknown option " + a);
      } else if (out.empty()) {
        out = a;
      } else {
        throw std::invalid_argument("unexpected argument " + a);
      }
    } catch (const std::exception& e) {
      return usage_error(usage, std::string("semm make-synthetic: ") + e.what());
    }
  }
  if (out.empty()) return usage_error(usage, "semm make-synthetic: expected an output folder");
  return guarded("make-synthetic", [&] {
    std::error_code ec;
    if (fs::exists(out, ec) && !(fs::is_directory(out, ec) && fs::is_empty(out, ec)))
      throw std::runtime_error(out + ": output folder exists and is not empty");
    // Generate next to the target and rename at the end: no half-written dataset on failure.
    const fs::path target = fs::absolute(out);
    const fs::path tmp = target.parent_path() / ("." + target.filename().string() + ".partial" + std::to_string(::getpid()));
    try {
      write_synthetic_dataset(tmp.string(), int(ids), seed);
      if (fs::exists(target, ec)) fs::remove(target, ec);
      fs::rename(tmp, target);
    } catch (...) {
      fs::remove_all(tmp, ec);
      throw;
    }
    return 0;
  });
}

}  // namespace semm::prep
