// Sample sheets of a training run: input | reconstruction | expression edits | ages 20 / 45 / 65,
// as shaded renders of the displacement channel.
#include "semm/render.h"
#include "semm/train_eval.h"

namespace semm {

using render::make_sheet;
using render::render_shaded;
using render::RenderOptions;

namespace {
cv::Mat displacement(const Tensor& y) {
  auto v = y.to_host();
  cv::Mat m(256, 256, CV_32F);
  std::copy(v.begin() + 65536, v.begin() + 2 * 65536, m.ptr<float>());
  return m;
}
}  // namespace

cv::Mat sample_sheet(const Model& trained, const HeldOutSample& s) {
  const Model m = with_eval_noise(trained);
  NoGrad ng;
  RenderOptions ro;
  Latent z = m.encode(network_input(s.x, s.lines));
  std::vector<cv::Mat> tiles{render_shaded(s.x, ro), render_shaded(displacement(m.decode(z)), ro)};
  std::vector<std::string> labels{"input", "reconstruction"};
  for (const char* e : {"2_smile", "19_brow_raiser", "4_anger"}) {
    tiles.push_back(render_shaded(displacement(m.decode(m.transform_expression(z, e))), ro));
    labels.push_back(e);
  }
  for (float a : {20.f, 45.f, 65.f}) {
    tiles.push_back(render_shaded(displacement(m.decode(m.transform_age(z, a, AgeUnit::Years))), ro));
    labels.push_back("age " + std::to_string(int(a)));
  }
  return make_sheet(tiles, labels, 4);
}

}  // namespace semm
