// Sample sheets of a training run (input | reconstruction | edits | ages).
#include <opencv2/imgproc.hpp>

#include "semm/train_eval.h"

namespace semm {

namespace {
cv::Mat channel1(const Tensor& y) {
  auto v = y.to_host();
  cv::Mat m(256, 256, CV_32F);
  std::copy(v.begin() + 65536, v.begin() + 2 * 65536, m.ptr<float>());
  return m;
}
// Plain preview until the shaded renderer is wired in: displacement mapped to grey.
cv::Mat preview(const cv::Mat& x) {
  cv::Mat g;
  x.convertTo(g, CV_8U, 255.0 * 4, 128.0);
  cv::cvtColor(g, g, cv::COLOR_GRAY2BGR);
  return g;
}
}  // namespace

cv::Mat sample_sheet(const Model& m, const HeldOutSample& s) {
  NoGrad ng;
  Latent z = m.encode(network_input(s.x, s.lines));
  std::vector<cv::Mat> tiles{preview(s.x), preview(channel1(m.decode(z)))};
  for (const char* e : {"2_smile", "19_brow_raiser", "4_anger"}) tiles.push_back(preview(channel1(m.decode(m.transform_expression(z, e)))));
  for (float a : {20.f, 45.f, 65.f}) tiles.push_back(preview(channel1(m.decode(m.transform_age(z, a, AgeUnit::Years)))));
  cv::Mat sheet;
  cv::hconcat(tiles, sheet);
  return sheet;
}

}  // namespace semm
