// Comparing two wrinkle-line maps: tolerant precision / recall / F1 and the distance-field error.
#pragma once

#include <opencv2/core.hpp>

#include <array>

namespace semm::prep {

constexpr int kNumTolerances = 3;  // 0, 1 and 2 pixels

// Pixel counts of one comparison (or a sum of several, so groups pool them).
struct LineMatchCounts {
  std::array<double, kNumTolerances> ours_hit{};  // our line pixels within r of a reference line pixel
  std::array<double, kNumTolerances> ref_hit{};   // reference line pixels within r of one of ours
  double ours_total = 0, ref_total = 0;
  double df_abs_error_sum = 0;  // sum over maps of mean |t_ours - t_ref|
  int maps = 0;

  LineMatchCounts& operator+=(const LineMatchCounts& o);
  // Precision with tolerance r (index 0..2 for r = 0, 1, 2 px): fraction of our line pixels
  // within Euclidean distance r of a reference line pixel. Recall: the symmetric fraction.
  // Both are pooled over the summed maps. An empty side counts as precision/recall 1.
  double precision(int r) const;
  double recall(int r) const;
  double f1(int r) const;
  double df_error() const;  // mean over maps of the mean absolute difference of t (§9.5, in [0,1])
};

// Compares two CV_8UC1 line maps of the same size (non-zero = line).
LineMatchCounts compare_lines(const cv::Mat& ours, const cv::Mat& ref);

}  // namespace semm::prep
