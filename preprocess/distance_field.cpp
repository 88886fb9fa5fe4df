#include "preprocess/distance_field.h"

#include <opencv2/imgproc.hpp>

#include <limits>
#include <stdexcept>

namespace semm::prep {

cv::Mat line_distance(const cv::Mat& lines) {
  if (lines.empty() || lines.type() != CV_8UC1)
    throw std::invalid_argument("line_distance: line map must be a non-empty CV_8UC1 image");
  if (cv::countNonZero(lines) == 0)
    return cv::Mat(lines.size(), CV_32FC1, cv::Scalar(std::numeric_limits<float>::infinity()));
  // cv::distanceTransform measures the distance to the nearest zero pixel: make lines zero.
  cv::Mat bg;
  cv::compare(lines, 0, bg, cv::CMP_EQ);
  cv::Mat d;
  cv::distanceTransform(bg, d, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  d /= double(lines.rows);
  return d;
}

cv::Mat truncated_distance(const cv::Mat& lines, int out_size) {
  cv::Mat d = line_distance(lines);
  cv::Mat t(d.size(), CV_32FC1);
  for (int r = 0; r < d.rows; ++r) {
    const float* s = d.ptr<float>(r);
    float* o = t.ptr<float>(r);
    // min(d, 0.05) / 0.05 computed in double as numpy does on the float64 EDT, then rounded.
    for (int c = 0; c < d.cols; ++c) o[c] = float(std::min(double(s[c]), kDfTruncate) / kDfTruncate);
  }
  if (out_size > 0 && t.rows != out_size) {
    cv::Mat r;
    cv::resize(t, r, cv::Size(out_size, out_size), 0, 0, cv::INTER_NEAREST);
    t = r;
  }
  return t;
}

cv::Mat normalize_distance(const cv::Mat& t) {
  CV_Assert(t.type() == CV_32FC1);
  cv::Mat xs(t.size(), CV_32FC1);
  for (int r = 0; r < t.rows; ++r) {
    const float* s = t.ptr<float>(r);
    float* o = xs.ptr<float>(r);
    for (int c = 0; c < t.cols; ++c) o[c] = (s[c] - kSegMean) / kSegStd;
  }
  return xs;
}

cv::Mat denormalize_distance(const cv::Mat& xs) {
  CV_Assert(xs.type() == CV_32FC1);
  cv::Mat t;
  xs.convertTo(t, CV_32F, kSegStd, kSegMean);
  return t;
}

cv::Mat distance_field(const cv::Mat& lines, int out_size) {
  return normalize_distance(truncated_distance(lines, out_size));
}

}  // namespace semm::prep
