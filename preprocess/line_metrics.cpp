#include "preprocess/line_metrics.h"

#include "preprocess/distance_field.h"

#include <opencv2/imgproc.hpp>

#include <stdexcept>

namespace semm::prep {
namespace {

// Pixel distance (not divided by H) to the nearest line pixel of `lines`; +inf-like when empty.
cv::Mat pixel_distance(const cv::Mat& lines) {
  if (cv::countNonZero(lines) == 0) return cv::Mat(lines.size(), CV_32FC1, cv::Scalar(1e9));
  cv::Mat bg, d;
  cv::compare(lines, 0, bg, cv::CMP_EQ);
  cv::distanceTransform(bg, d, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  return d;
}

void count_hits(const cv::Mat& lines, const cv::Mat& dist_to_other, std::array<double, kNumTolerances>& hits,
                double& total) {
  for (int r = 0; r < lines.rows; ++r) {
    const uint8_t* l = lines.ptr<uint8_t>(r);
    const float* d = dist_to_other.ptr<float>(r);
    for (int c = 0; c < lines.cols; ++c) {
      if (!l[c]) continue;
      total += 1;
      for (int k = 0; k < kNumTolerances; ++k)
        if (d[c] <= float(k) + 1e-4f) hits[size_t(k)] += 1;
    }
  }
}

}  // namespace

LineMatchCounts& LineMatchCounts::operator+=(const LineMatchCounts& o) {
  for (int k = 0; k < kNumTolerances; ++k) {
    ours_hit[size_t(k)] += o.ours_hit[size_t(k)];
    ref_hit[size_t(k)] += o.ref_hit[size_t(k)];
  }
  ours_total += o.ours_total;
  ref_total += o.ref_total;
  df_abs_error_sum += o.df_abs_error_sum;
  maps += o.maps;
  return *this;
}

double LineMatchCounts::precision(int r) const {
  return ours_total > 0 ? ours_hit[size_t(r)] / ours_total : 1.0;
}
double LineMatchCounts::recall(int r) const { return ref_total > 0 ? ref_hit[size_t(r)] / ref_total : 1.0; }
double LineMatchCounts::f1(int r) const {
  const double p = precision(r), q = recall(r);
  return p + q > 0 ? 2 * p * q / (p + q) : 0.0;
}
double LineMatchCounts::df_error() const { return maps > 0 ? df_abs_error_sum / maps : 0.0; }

LineMatchCounts compare_lines(const cv::Mat& ours, const cv::Mat& ref) {
  if (ours.type() != CV_8UC1 || ref.type() != CV_8UC1 || ours.size() != ref.size())
    throw std::invalid_argument("compare_lines: need two CV_8UC1 maps of the same size");
  LineMatchCounts m;
  count_hits(ours, pixel_distance(ref), m.ours_hit, m.ours_total);
  count_hits(ref, pixel_distance(ours), m.ref_hit, m.ref_total);
  const cv::Mat ta = truncated_distance(ours, 0), tb = truncated_distance(ref, 0);
  m.df_abs_error_sum = cv::norm(ta, tb, cv::NORM_L1) / double(ta.total());
  m.maps = 1;
  return m;
}

}  // namespace semm::prep
