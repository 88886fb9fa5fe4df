// Helpers of the editing tests (tests/test_editing*.cpp): temp folders, argv calls of the CLI
// functions, checkpoints with random or golden weights, synthetic input maps.
#pragma once

#include <opencv2/core.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <functional>
#include <string>
#include <vector>

#include "preprocess/map_io.h"
#include "preprocess/synthetic.h"
#include "semm/model.h"

namespace semm::test {

inline std::string edit_tmpdir(const std::string& name) {
  namespace fs = std::filesystem;
  fs::path p = fs::path(SEMM_BINARY_DIR) / "test_tmp" / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

// Calls a CLI function (semm/cli.h) with argv = {cmd, args...}.
inline int call_cli(int (*fn)(int, char**), const std::string& cmd, std::vector<std::string> args) {
  args.insert(args.begin(), cmd);
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  return fn(int(args.size()), argv.data());
}

// Files in a folder (names only, sorted), including hidden temporaries.
inline std::vector<std::string> list_dir(const std::string& dir) {
  std::vector<std::string> v;
  std::error_code ec;
  for (auto& e : std::filesystem::directory_iterator(dir, ec)) v.push_back(e.path().filename().string());
  std::sort(v.begin(), v.end());
  return v;
}

inline std::string file_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

// A random-weights small-config checkpoint with noise strengths 0.3 (so noise matters), and a
// synthetic 16-bit input map, in `dir`. Returns {checkpoint, map}.
inline std::pair<std::string, std::string> random_checkpoint_and_map(const std::string& dir, uint64_t seed = 7) {
  Model m(SemmConfig::small(), seed);
  for (auto& [n, t] : m.params())
    if (n.find("noise.weight") != std::string::npos) t.copy_from_host(std::vector<float>{0.3f}.data());
  const std::string ckpt = dir + "/random.safetensors", map = dir + "/input.png";
  m.save(ckpt);
  auto who = prep::synthetic_identity(0, 3);
  prep::write_dpmap_png(map, prep::make_synthetic_map(who, 0).x);
  return {ckpt, map};
}

}  // namespace semm::test
