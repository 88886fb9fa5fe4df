// Evaluates the classical wrinkle-line extractor (preprocess/line_extract.h) against the line maps
// of the original's sketch-simplification network (facescape_sample/*/mask_simp_v6), beside the
// plain high-pass threshold baseline.
//
//   eval_lines [data_dir]     default: <repo>/../shared/data/facescape_sample
//
// Metrics per identity and per group (tuned on 122, 212, 344, 393; held out 340, 395, 527):
// precision / recall / F1 with 0, 1, 2 px tolerance (pixel counts pooled over the group's maps)
// and the mean absolute difference of the truncated distance fields t of spec §9.5.
// Machine-readable lines: BENCH case=... unit=... ours=... ref=... speedup=...; ref is the baseline
// at k = 1 std; speedup = ours/ref for higher-is-better metrics, ref/ours for errors and times.
#include "preprocess/line_extract.h"
#include "preprocess/line_metrics.h"
#include "preprocess/map_io.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using namespace semm::prep;

namespace {

struct Method {
  const char* name;
  std::function<cv::Mat(const cv::Mat&)> run;
  std::map<std::string, LineMatchCounts> per_id;
  double seconds = 0;
  int maps = 0;
};

LineMatchCounts group(const Method& m, const std::vector<std::string>& ids) {
  LineMatchCounts t;
  for (const auto& id : ids) {
    auto it = m.per_id.find(id);
    if (it != m.per_id.end()) t += it->second;
  }
  return t;
}

void print_row(const char* method, const std::string& who, const LineMatchCounts& c) {
  std::printf("%-14s %-9s %4d | %.3f %.3f %.3f | %.3f %.3f %.3f | %.3f %.3f %.3f | %.4f\n", method, who.c_str(),
              c.maps, c.precision(0), c.precision(1), c.precision(2), c.recall(0), c.recall(1), c.recall(2), c.f1(0),
              c.f1(1), c.f1(2), c.df_error());
}

void bench(const std::string& name, const char* unit, double ours, double ref, bool higher_better) {
  const double speedup = higher_better ? (ref > 0 ? ours / ref : 0) : (ours > 0 ? ref / ours : 0);
  std::printf("BENCH case=%s unit=%s ours=%.4f ref=%.4f speedup=%.3f\n", name.c_str(), unit, ours, ref, speedup);
}

}  // namespace

int main(int argc, char** argv) {
  const fs::path repo = fs::path(__FILE__).parent_path().parent_path();
  const std::string root = argc > 1 ? argv[1] : (repo / ".." / "shared" / "data" / "facescape_sample").string();
  if (!fs::is_directory(root)) {
    std::fprintf(stderr, "%s: data folder not found (pass the facescape_sample folder as argument)\n", root.c_str());
    return 1;
  }
  const std::vector<std::string> tuned = {"122", "212", "344", "393"}, held = {"340", "395", "527"};
  std::vector<Method> methods;
  methods.push_back({"ours", [](const cv::Mat& x) { return extract_lines(x); }, {}});
  methods.push_back({"baseline_k1", [](const cv::Mat& x) { return threshold_lines(x, 1.0f); }, {}});
  methods.push_back({"baseline_k1.5", [](const cv::Mat& x) { return threshold_lines(x, 1.5f); }, {}});

  std::vector<std::string> ids;
  for (const auto& e : fs::directory_iterator(root))
    if (fs::is_directory(e.path() / "dpmap") && fs::is_directory(e.path() / "mask_simp_v6"))
      ids.push_back(e.path().filename().string());
  std::sort(ids.begin(), ids.end());
  try {
    for (const auto& id : ids) {
      std::vector<fs::path> files;
      for (const auto& f : fs::directory_iterator(fs::path(root) / id / "dpmap"))
        if (f.path().extension() == ".png") files.push_back(f.path());
      std::sort(files.begin(), files.end());
      for (const auto& f : files) {
        const cv::Mat x = read_dpmap(f.string());
        const cv::Mat ref = read_line_map((fs::path(root) / id / "mask_simp_v6" / f.filename()).string());
        for (auto& m : methods) {
          const auto t0 = std::chrono::steady_clock::now();
          const cv::Mat lines = m.run(x);
          m.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          ++m.maps;
          m.per_id[id] += compare_lines(lines, ref);
        }
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }

  std::printf("%-14s %-9s %4s | %-17s | %-17s | %-17s | %s\n", "method", "ids", "maps", "precision 0/1/2px",
              "recall 0/1/2px", "F1 0/1/2px", "DF err");
  std::vector<std::string> held_present, tuned_present;
  for (const auto& id : ids)
    (std::find(tuned.begin(), tuned.end(), id) != tuned.end() ? tuned_present : held_present).push_back(id);
  for (auto& m : methods) {
    for (const auto& id : ids) print_row(m.name, id, m.per_id[id]);
    print_row(m.name, "tuned", group(m, tuned_present));
    print_row(m.name, "held-out", group(m, held_present));
    print_row(m.name, "all", group(m, ids));
    std::printf("%-14s time %.2f ms/map\n\n", m.name, 1e3 * m.seconds / std::max(1, m.maps));
  }
  const Method &ours = methods[0], &base = methods[1];
  for (const auto& [tag, who] : {std::pair{"tune", tuned_present}, std::pair{"test", held_present},
                                 std::pair{"all", ids}}) {
    const LineMatchCounts o = group(ours, who), b = group(base, who);
    for (int r = 0; r < kNumTolerances; ++r) {
      const std::string px = std::to_string(r) + "px_" + tag;
      bench("lines_f1_" + px, "ratio", o.f1(r), b.f1(r), true);
      bench("lines_precision_" + px, "ratio", o.precision(r), b.precision(r), true);
      bench("lines_recall_" + px, "ratio", o.recall(r), b.recall(r), true);
    }
    bench(std::string("lines_df_err_") + tag, "abs_t", o.df_error(), b.df_error(), false);
  }
  bench("lines_time_per_map", "ms", 1e3 * ours.seconds / std::max(1, ours.maps),
        1e3 * base.seconds / std::max(1, base.maps), false);
  return 0;
}
