// What `semm train` shows and writes: a progress bar, a CSV of every loss term, a loss-curve
// PNG and sample sheets.
#pragma once
#include <opencv2/core.hpp>

#include <chrono>
#include <fstream>
#include <map>
#include <string>
#include <vector>

namespace semm {

class LossLog {
 public:
  // Opens <path>; when resuming, keeps the rows of calls < first_call and drops the rest (rows a
  // crash wrote after the last checkpoint).
  LossLog(const std::string& path, long first_call);
  void add(long call, long iteration, bool generator, const std::map<std::string, float>& losses);
  // Redraws the loss curves (G total, D total and the main terms) into a PNG (atomically).
  void plot(const std::string& png_path) const;

 private:
  std::string path_;
  std::vector<std::string> columns_;
  std::vector<std::pair<long, std::map<std::string, float>>> rows_;
  void rewrite() const;
};

class ProgressBar {
 public:
  ProgressBar(long total, long start, bool enabled);
  void update(long done, const std::map<std::string, float>& shown);
  void finish();

 private:
  long total_, start_;
  bool enabled_;
  std::chrono::steady_clock::time_point t0_;
};

}  // namespace semm
