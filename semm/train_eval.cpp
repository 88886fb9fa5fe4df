#include "semm/train_eval.h"

#include <opencv2/imgproc.hpp>

#include "preprocess/distance_field.h"
#include "preprocess/line_extract.h"
#include "preprocess/line_metrics.h"
#include "preprocess/synthetic.h"

namespace semm {

std::vector<HeldOutSample> synthetic_heldout(int n_ids, uint64_t seed) {
  std::vector<HeldOutSample> out;
  for (int i = 0; i < n_ids; ++i) {
    auto who = prep::synthetic_identity(i, seed);
    for (int e = 0; e < 20; ++e) {
      auto m = prep::make_synthetic_map(who, e);
      out.push_back({m.x, m.lines});
    }
  }
  return out;
}

Tensor network_input(const cv::Mat& x, const cv::Mat& lines) {
  cv::Mat df = prep::distance_field(lines);
  std::vector<float> v(2 * 256 * 256);
  for (int r = 0; r < 256; ++r)
    for (int c = 0; c < 256; ++c) {
      v[size_t(r * 256 + c)] = df.at<float>(r, c);
      v[size_t(65536 + r * 256 + c)] = x.at<float>(r, c);
    }
  return Tensor::from_host(v, {1, 2, 256, 256});
}

static cv::Mat channel(const std::vector<float>& y, int b, int c) {
  cv::Mat m(256, 256, CV_32F);
  std::copy(y.begin() + (b * 2 + c) * 65536, y.begin() + (b * 2 + c + 1) * 65536, m.ptr<float>());
  return m;
}

Model with_eval_noise(const Model& trained) {
  Model m = trained;
  m.set_fixed_noise(20221023);
  return m;
}

EvalResult evaluate(const Model& trained, const std::vector<HeldOutSample>& samples) {
  const Model m = with_eval_noise(trained);
  NoGrad ng;
  EvalResult r;
  prep::LineMatchCounts counts;
  for (size_t i = 0; i < samples.size(); i += 8) {
    std::vector<Tensor> xs;
    for (size_t j = i; j < std::min(samples.size(), i + 8); ++j) xs.push_back(network_input(samples[j].x, samples[j].lines));
    Tensor x = ops::concat(xs, 0);
    auto y = m.decode(m.encode(x)).to_host();
    for (size_t j = 0; j < xs.size(); ++j) {
      cv::Mat rec = channel(y, int(j), 1);
      r.l1_disp += cv::norm(rec, samples[i + j].x, cv::NORM_L1) / 65536.0;
      counts += prep::compare_lines(prep::extract_lines(rec), samples[i + j].lines);
      ++r.n;
    }
  }
  r.l1_disp /= std::max(r.n, 1);
  r.f1_1px = counts.f1(1);
  return r;
}

double df_in_range_fraction(const Model& trained, const Tensor& x) {
  const Model m = with_eval_noise(trained);
  NoGrad ng;
  auto y = m.decode(m.encode(x)).to_host();
  const size_t plane = 65536, B = y.size() / (2 * plane);
  size_t inside = 0;
  for (size_t b = 0; b < B; ++b)
    for (size_t i = 0; i < plane; ++i) {
      const float v = y[b * 2 * plane + i];
      inside += v > -0.1f && v < 0.f;
    }
  return B ? double(inside) / double(B * plane) : 0.0;
}

}  // namespace semm
