#include "semm/sketch_net.h"

#include <opencv2/core.hpp>

#include <stdexcept>

#include "preprocess/line_extract.h"
#include "semm/safetensors.h"

namespace semm {

using namespace ops;

std::vector<SketchLayer> sketch_layers(int d) {
  auto w = [d](int c) { return std::max(1, c / d); };
  // (transposed, out, k, stride, pad) per layer of §10.3; every layer has a bias, ReLU between
  std::vector<std::tuple<bool, int, int, int, int>> t = {
      {false, w(48), 5, 2, 2},    {false, w(128), 3, 1, 1},  {false, w(128), 3, 1, 1}, {false, w(128), 3, 2, 1},
      {false, w(256), 3, 1, 1},   {false, w(256), 3, 1, 1},  {false, w(256), 3, 2, 1}, {false, w(512), 3, 1, 1},
      {false, w(1024), 3, 1, 1},  {false, w(1024), 3, 1, 1}, {false, w(1024), 3, 1, 1}, {false, w(1024), 3, 1, 1},
      {false, w(512), 3, 1, 1},   {false, w(256), 3, 1, 1},  {true, w(256), 4, 2, 1},  {false, w(256), 3, 1, 1},
      {false, w(128), 3, 1, 1},   {true, w(128), 4, 2, 1},   {false, w(128), 3, 1, 1}, {false, w(48), 3, 1, 1},
      {true, w(48), 4, 2, 1},     {false, w(24), 3, 1, 1},   {false, 1, 3, 1, 1}};
  std::vector<SketchLayer> out;
  int in = 1;
  for (size_t i = 0; i < t.size(); ++i) {
    auto [tr, o, k, s, p] = t[i];
    out.push_back({int(2 * i), tr, in, o, k, s, p});
    in = o;
  }
  return out;
}

std::vector<ParamSpec> sketch_param_specs(int d) {
  std::vector<ParamSpec> s;
  for (auto& l : sketch_layers(d)) {
    Shape w = l.transposed ? Shape{l.in, l.out, l.k, l.k} : Shape{l.out, l.in, l.k, l.k};
    s.push_back({std::to_string(l.index) + ".weight", w, w, Init::Normal});
    s.push_back({std::to_string(l.index) + ".bias", {l.out}, {l.out}, Init::Zeros});
  }
  return s;
}

SketchNet::SketchNet(ParamMap params, int width_div) : params_(std::move(params)), layers_(sketch_layers(width_div)) {
  for (auto& s : sketch_param_specs(width_div)) {
    auto it = params_.find(s.name);
    if (it == params_.end()) throw std::invalid_argument("sketch net: missing parameter " + s.name);
    if (it->second.shape() != s.shape)
      throw std::invalid_argument("sketch net: " + s.name + " has shape " + shape_str(it->second.shape()) + ", expected " +
                                  shape_str(s.shape));
  }
}

SketchNet SketchNet::load(const std::string& path) {
  SafetensorsFile f = read_safetensors(path);
  ParamMap p;
  std::string errors;
  for (auto& s : sketch_param_specs(1)) {
    auto it = f.tensors.find(s.name);
    if (it == f.tensors.end()) {
      errors += "\n  missing tensor '" + s.name + "'";
      continue;
    }
    if (it->second.shape != s.shape) {
      errors += "\n  tensor '" + s.name + "' has shape " + shape_str(it->second.shape) + ", expected " + shape_str(s.shape);
      continue;
    }
    p[s.name] = Tensor::from_host(it->second.data, s.shape);
  }
  for (auto& [n, t] : f.tensors)
    if (!p.count(n) && errors.find("'" + n + "'") == std::string::npos) errors += "\n  unexpected tensor '" + n + "'";
  if (!errors.empty()) throw std::runtime_error(path + ": not the sketch-simplification network's weights:" + errors);
  return SketchNet(std::move(p), 1);
}

Tensor SketchNet::forward(const Tensor& t) const {
  Tensor h = t;
  for (size_t i = 0; i < layers_.size(); ++i) {
    const auto& l = layers_[i];
    std::string n = std::to_string(l.index);
    const Tensor& w = params_.at(n + ".weight");
    const Tensor& b = params_.at(n + ".bias");
    h = l.transposed ? conv_transpose2d(h, w, l.stride, l.pad) : conv2d(h, w, Tensor(), l.stride, l.pad);
    h = i + 1 < layers_.size() ? bias_lrelu(h, b, 0.f, 1.f) : sigmoid(add(h, reshape(b, {1, b.dim(0), 1, 1})));
  }
  return h;
}

cv::Mat SketchNet::extract_lines(const cv::Mat& x) const {
  const double kMean = 0.9664423107454593, kStd = 0.08583666033640507;  // sketch/model_mse.py
  cv::Mat dark = prep::valley_darkness(x);  // 1 - NL-means-denoised pencil image / 255
  int H = x.rows, W = x.cols, PH = (H + 7) / 8 * 8, PW = (W + 7) / 8 * 8;
  std::vector<float> v(size_t(PH) * PW);
  for (int r = 0; r < PH; ++r)
    for (int c = 0; c < PW; ++c) {  // ReplicationPad2d((0, pw, 0, ph))
      float g = 1.f - dark.at<float>(std::min(r, H - 1), std::min(c, W - 1));
      v[size_t(r) * PW + c] = float((g - kMean) / kStd);
    }
  NoGrad ng;
  auto p = forward(Tensor::from_host(v, {1, 1, PH, PW})).to_host();
  cv::Mat out(PH, PW, CV_8UC1);  // like the original, a padded input is not cropped back
  for (int r = 0; r < PH; ++r)
    for (int c = 0; c < PW; ++c) out.at<uint8_t>(r, c) = p[size_t(r) * PW + c] > 0.5f ? 0 : 255;
  return out;
}

}  // namespace semm
