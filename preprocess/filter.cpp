#include "preprocess/filter.h"

#include "preprocess/map_io.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <stdexcept>

namespace semm::prep {

cv::Mat filter_dpmap(const cv::Mat& dpmap_u16) {
  if (dpmap_u16.empty() || dpmap_u16.type() != CV_16UC1)
    throw std::invalid_argument("filter_dpmap: input must be a non-empty CV_16UC1 map");
  cv::Mat small;
  cv::resize(dpmap_u16, small, cv::Size(kMapSize, kMapSize), 0, 0, cv::INTER_AREA);
  // scale_disp in float32, operation by operation like numpy: (float32(v) - 32768) / 32768 * 0.914.
  cv::Mat img(small.size(), CV_32FC1);
  for (int r = 0; r < small.rows; ++r) {
    const uint16_t* s = small.ptr<uint16_t>(r);
    float* d = img.ptr<float>(r);
    for (int c = 0; c < small.cols; ++c) d[c] = (float(s[c]) - 32768.0f) / 32768.0f * 0.914f;
  }
  cv::Mat f, low;
  cv::bilateralFilter(img, f, 7, 2.0, 0.6);
  cv::GaussianBlur(f, low, cv::Size(11, 11), 10.0);
  cv::Mat out(f.size(), CV_16UC1);
  for (int r = 0; r < f.rows; ++r) {
    const float* a = f.ptr<float>(r);
    const float* b = low.ptr<float>(r);
    uint16_t* d = out.ptr<uint16_t>(r);
    for (int c = 0; c < f.cols; ++c) {
      const float res = a[c] - b[c];
      float v = res / 0.914f * 32768.0f + 32768.0f;
      // C-style truncation toward zero; the original has no clamp (values stay near 32768),
      // clamp only so that a pathological input cannot wrap around.
      v = std::trunc(v);
      d[c] = uint16_t(v < 0.0f ? 0.0f : (v > 65535.0f ? 65535.0f : v));
    }
  }
  return out;
}

cv::Mat load_face_mask(const std::string& mask_path, cv::Size size) {
  cv::Mat m = cv::imread(mask_path, cv::IMREAD_UNCHANGED);
  if (m.empty()) throw std::runtime_error(mask_path + ": cannot read face mask (missing or corrupt)");
  if (m.depth() != CV_8U) throw std::runtime_error(mask_path + ": face mask must be 8-bit");
  if (m.channels() > 1) {
    cv::Mat c0;
    cv::extractChannel(m, c0, 0);  // [..., 0] as the evaluators do
    m = c0;
  }
  cv::Mat r;
  cv::resize(m, r, size, 0, 0, cv::INTER_LINEAR);
  return r;
}

void apply_face_mask_u16(cv::Mat& dpmap_u16, const cv::Mat& mask) {
  CV_Assert(dpmap_u16.type() == CV_16UC1 && mask.type() == CV_8UC1 && mask.size() == dpmap_u16.size());
  dpmap_u16.setTo(cv::Scalar(32768), mask == 0);
}

void apply_face_mask(cv::Mat& x, const cv::Mat& mask) {
  CV_Assert(x.type() == CV_32FC1 && mask.type() == CV_8UC1 && mask.size() == x.size());
  x.setTo(cv::Scalar(0.0), mask == 0);
}

}  // namespace semm::prep
