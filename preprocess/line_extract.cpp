#include "preprocess/line_extract.h"

#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>

#include <algorithm>
#include <stdexcept>
#include <vector>

namespace semm::prep {
namespace {

void require_map(const cv::Mat& m, const char* who) {
  if (m.empty() || m.type() != CV_32FC1) throw std::invalid_argument(std::string(who) + ": map must be CV_32FC1");
}

}  // namespace

cv::Mat valley_darkness(const cv::Mat& x, const LineExtractParams& p) {
  require_map(x, "valley_darkness");
  double sum = 0;
  size_t n = 0;
  for (int r = 0; r < x.rows; ++r) {
    const float* v = x.ptr<float>(r);
    for (int c = 0; c < x.cols; ++c)
      if (v[c] < 0) sum += v[c], ++n;
  }
  // The original divides by |mean of negatives| (NaN without negatives); a flat map has no lines.
  if (n == 0) return cv::Mat::zeros(x.size(), CV_32FC1);
  const float inv_scale = float(double(n) / -sum);
  cv::Mat g8(x.size(), CV_8UC1);
  for (int r = 0; r < x.rows; ++r) {
    const float* v = x.ptr<float>(r);
    uint8_t* o = g8.ptr<uint8_t>(r);
    for (int c = 0; c < x.cols; ++c) {
      const float dark = std::min(std::max(-v[c] * inv_scale * p.pencil_scale, 0.0f), 1.0f);
      o[c] = uint8_t((1.0f - dark) * 255.0f);  // truncating cast, as uint8(g·255)
    }
  }
  cv::Mat den;
  cv::fastNlMeansDenoising(g8, den, p.nlm_h, 7, 21);
  cv::Mat dark;
  den.convertTo(dark, CV_32F, -1.0 / 255.0, 1.0);
  return dark;
}

cv::Mat select_line_pieces(const cv::Mat& darkness, const LineExtractParams& p) {
  require_map(darkness, "select_line_pieces");
  cv::Mat cand;
  cv::compare(darkness, double(p.low), cand, cv::CMP_GT);
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(cand, labels, stats, centroids, 8, CV_32S);
  std::vector<double> mass(size_t(n), 0.0);
  for (int r = 0; r < labels.rows; ++r) {
    const int* l = labels.ptr<int>(r);
    const float* d = darkness.ptr<float>(r);
    for (int c = 0; c < labels.cols; ++c)
      if (l[c] > 0) mass[size_t(l[c])] += double(d[c] - p.low);
  }
  std::vector<uint8_t> keep(size_t(n), 0);
  for (int i = 1; i < n; ++i)
    keep[size_t(i)] = mass[size_t(i)] >= p.min_mass && stats.at<int>(i, cv::CC_STAT_AREA) >= p.min_area ? 255 : 0;
  cv::Mat out(labels.size(), CV_8UC1);
  for (int r = 0; r < labels.rows; ++r) {
    const int* l = labels.ptr<int>(r);
    uint8_t* o = out.ptr<uint8_t>(r);
    for (int c = 0; c < labels.cols; ++c) o[c] = keep[size_t(l[c])];
  }
  return out;
}

cv::Mat extract_lines(const cv::Mat& x, const LineExtractParams& p) {
  return select_line_pieces(valley_darkness(x, p), p);
}

cv::Mat threshold_lines(const cv::Mat& x, float k_std, float sigma) {
  require_map(x, "threshold_lines");
  cv::Mat g;
  cv::GaussianBlur(x, g, cv::Size(0, 0), sigma, sigma, cv::BORDER_REFLECT101);
  const cv::Mat hp = x - g;
  cv::Scalar mean, sd;
  cv::meanStdDev(hp, mean, sd);
  cv::Mat out;
  cv::compare(hp, -double(k_std) * sd[0], out, cv::CMP_LT);
  return out;
}

}  // namespace semm::prep
