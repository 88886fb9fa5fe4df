#include "semm/train_log.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <sstream>

#include "semm/safetensors.h"

namespace semm {

LossLog::LossLog(const std::string& path, long first_call) : path_(path) {
  std::ifstream in(path);
  std::string line;
  if (in && std::getline(in, line)) {
    std::vector<std::string> header;
    std::stringstream h(line);
    for (std::string c; std::getline(h, c, ',');) header.push_back(c);
    while (std::getline(in, line)) {
      std::stringstream s(line);
      std::vector<std::string> cells;
      for (std::string c; std::getline(s, c, ',');) cells.push_back(c);
      if (cells.size() < 3 || cells.size() > header.size()) continue;
      long call = std::stol(cells[0]);
      if (call >= first_call) continue;
      std::map<std::string, float> v;
      for (size_t i = 3; i < cells.size(); ++i)
        if (!cells[i].empty()) v[header[i]] = std::stof(cells[i]);
      v["_iteration"] = std::stof(cells[1]);
      v["_generator"] = cells[2] == "G" ? 1.f : 0.f;
      rows_.push_back({call, v});
    }
  }
  rewrite();
}

void LossLog::add(long call, long iteration, bool generator, const std::map<std::string, float>& losses) {
  auto v = losses;
  v["_iteration"] = float(iteration);
  v["_generator"] = generator ? 1.f : 0.f;
  rows_.push_back({call, v});
  bool new_col = false;
  for (auto& [k, x] : losses)
    if (std::find(columns_.begin(), columns_.end(), k) == columns_.end()) new_col = true;
  if (new_col) {
    rewrite();
    return;
  }
  std::ofstream out(path_, std::ios::app);
  out << call << ',' << iteration << ',' << (generator ? 'G' : 'D');
  for (auto& c : columns_) {
    out << ',';
    auto it = losses.find(c);
    if (it != losses.end()) out << it->second;
  }
  out << '\n';
}

void LossLog::rewrite() const {
  std::set<std::string> cols;
  for (auto& [c, v] : rows_)
    for (auto& [k, x] : v)
      if (k[0] != '_') cols.insert(k);
  for (const char* k : {"G_L1", "G_L1_dpmap", "G_FM", "total", "D_real"}) cols.insert(k);
  auto& self = const_cast<LossLog&>(*this);
  self.columns_.assign(cols.begin(), cols.end());
  std::ostringstream out;
  out << "call,iteration,step";
  for (auto& c : columns_) out << ',' << c;
  out << '\n';
  for (auto& [call, v] : rows_) {
    out << call << ',' << long(v.at("_iteration")) << ',' << (v.at("_generator") > 0.5f ? 'G' : 'D');
    for (auto& c : columns_) {
      out << ',';
      auto it = v.find(c);
      if (it != v.end()) out << it->second;
    }
    out << '\n';
  }
  write_file_atomic(path_, out.str());
}

void LossLog::plot(const std::string& png_path) const {
  const int W = 900, H = 520, L = 70, R = 20, T = 30, B = 50;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  struct Series {
    const char* key;
    bool generator;
    cv::Scalar color;
  };
  const Series series[] = {{"total", true, {200, 60, 20}}, {"total", false, {30, 30, 200}},
                           {"G_L1_dpmap", true, {40, 160, 40}}, {"G_FM", true, {160, 40, 160}},
                           {"G_L1_seg", true, {0, 140, 220}}};
  const char* names[] = {"G total", "D total", "G_L1_dpmap", "G_FM", "G_L1_seg"};
  double lo = 1e30, hi = -1e30;
  long c0 = rows_.empty() ? 0 : rows_.front().first, c1 = rows_.empty() ? 1 : std::max(rows_.back().first, c0 + 1);
  for (auto& s : series)
    for (auto& [c, v] : rows_)
      if ((v.at("_generator") > 0.5f) == s.generator && v.count(s.key) && std::isfinite(v.at(s.key)) && v.at(s.key) > 0)
        lo = std::min(lo, std::log10(double(v.at(s.key)))), hi = std::max(hi, std::log10(double(v.at(s.key))));
  if (lo > hi) lo = -1, hi = 1;
  if (hi - lo < 0.5) hi += 0.25, lo -= 0.25;
  auto px = [&](long c, double y) {
    return cv::Point(L + int(double(c - c0) / double(c1 - c0) * (W - L - R)), T + int((hi - y) / (hi - lo) * (H - T - B)));
  };
  cv::rectangle(img, {L, T}, {W - R, H - B}, {0, 0, 0});
  for (int k = int(std::ceil(lo)); k <= int(std::floor(hi)); ++k) {
    cv::line(img, px(c0, k), px(c1, k), {220, 220, 220});
    cv::putText(img, "1e" + std::to_string(k), {8, px(c0, k).y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0});
  }
  cv::putText(img, "calls " + std::to_string(c0) + " .. " + std::to_string(c1) + " (log10 loss)", {L, H - 15},
              cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0});
  for (size_t si = 0; si < 5; ++si) {
    const auto& s = series[si];
    cv::Point prev(-1, -1);
    for (auto& [c, v] : rows_) {
      if ((v.at("_generator") > 0.5f) != s.generator || !v.count(s.key) || !(v.at(s.key) > 0)) continue;
      cv::Point p = px(c, std::log10(double(v.at(s.key))));
      if (prev.x >= 0) cv::line(img, prev, p, s.color, 1, cv::LINE_AA);
      prev = p;
    }
    cv::putText(img, names[si], {W - R - 130, T + 18 + int(si) * 18}, cv::FONT_HERSHEY_SIMPLEX, 0.5, s.color);
  }
  std::vector<uchar> buf;
  cv::imencode(".png", img, buf);
  write_file_atomic(png_path, std::string(buf.begin(), buf.end()));
}

ProgressBar::ProgressBar(long total, long start, bool enabled)
    : total_(total), start_(start), enabled_(enabled), t0_(std::chrono::steady_clock::now()) {}

void ProgressBar::update(long done, const std::map<std::string, float>& shown) {
  if (!enabled_) return;
  double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
  double rate = secs > 0 ? double(done - start_) / secs : 0;
  double eta = rate > 0 ? double(total_ - done) / rate : 0;
  const int width = 24;
  int fill = total_ > 0 ? int(double(done) / double(total_) * width) : 0;
  std::string bar(size_t(fill), '#');
  bar.resize(width, '.');
  std::fprintf(stderr, "\r[%s] %ld/%ld  %.2f it/s  ETA %dm%02ds", bar.c_str(), done, total_, rate, int(eta) / 60,
               int(eta) % 60);
  for (auto& [k, v] : shown) std::fprintf(stderr, "  %s %.4g", k.c_str(), v);
  std::fprintf(stderr, "   ");
  std::fflush(stderr);
}

void ProgressBar::finish() {
  if (enabled_) std::fprintf(stderr, "\n");
}

}  // namespace semm
