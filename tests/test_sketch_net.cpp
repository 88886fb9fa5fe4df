// The sketch-simplification network on our layers: the original's parameter count, and the
// forward of a narrow copy with random weights against a double-precision host reference.
#include <doctest/doctest.h>

#include <cmath>
#include <map>
#include <random>

#include "reference_ops.h"
#include "semm/safetensors.h"
#include "semm/sketch_net.h"

using namespace semm;
namespace R = semm::ref;

TEST_CASE("sketch net: the original's 44,387,249 parameters") {
  int64_t n = 0;
  for (auto& s : sketch_param_specs(1)) n += numel_of(s.shape);
  CHECK(n == 44387249);
  CHECK(sketch_layers(1).size() == 23);
  CHECK(sketch_layers(1).back().index == 44);
}

TEST_CASE("sketch net forward equals a double reference (narrow copy, random weights)") {
  const int div = 16;
  std::mt19937 rng(4);
  std::normal_distribution<double> nd;
  ParamMap p;
  std::map<std::string, R::T> host;
  for (auto& s : sketch_param_specs(div)) {
    int64_t fan_in = s.shape.size() == 4 ? s.shape[1] * s.shape[2] * s.shape[3] : 1;
    double std = s.name.find("bias") != std::string::npos ? 0.05 : std::sqrt(2.0 / double(fan_in));
    R::T t{s.shape, {}};
    for (int64_t i = 0; i < numel_of(s.shape); ++i) t.v.push_back(double(float(nd(rng) * std)));
    std::vector<float> f(t.v.begin(), t.v.end());
    p[s.name] = Tensor::from_host(f, s.shape);
    host[s.name] = t;
  }
  SketchNet net(p, div);
  R::T x{{1, 1, 16, 24}, {}};
  for (int i = 0; i < 16 * 24; ++i) x.v.push_back(double(float(nd(rng))));
  std::vector<float> xf(x.v.begin(), x.v.end());
  NoGrad ng;
  auto got = net.forward(Tensor::from_host(xf, x.shape)).to_host();
  R::T h = x;
  auto layers = sketch_layers(div);
  for (size_t i = 0; i < layers.size(); ++i) {
    const auto& l = layers[i];
    const R::T& w = host[std::to_string(l.index) + ".weight"];
    const R::T& b = host[std::to_string(l.index) + ".bias"];
    h = l.transposed ? R::conv_transpose2d(h, w, l.stride, l.pad, 0) : R::conv2d(h, w, l.stride, l.pad);
    int64_t S = h.dim(2) * h.dim(3);
    for (size_t j = 0; j < h.v.size(); ++j) {
      double v = h.v[j] + b.v[size_t((int64_t(j) / S) % h.dim(1))];
      h.v[j] = i + 1 < layers.size() ? std::max(v, 0.0) : 1.0 / (1.0 + std::exp(-v));
    }
  }
  REQUIRE(h.shape == Shape{1, 1, 16, 24});
  double e = 0, m = 0;
  for (size_t j = 0; j < got.size(); ++j) e = std::max(e, std::fabs(got[j] - h.v[j])), m = std::max(m, std::fabs(h.v[j]));
  CHECK(e <= 1e-4 * m + 1e-5);
  // the whole extraction pipeline runs and yields a 0/255 map
  cv::Mat xm(32, 40, CV_32F);
  cv::randn(xm, 0.0, 0.05);
  SketchNet small(p, div);
  cv::Mat lines = small.extract_lines(xm);
  CHECK(lines.rows == 32);
  CHECK(lines.cols == 40);
  for (int r = 0; r < lines.rows; ++r)
    for (int c = 0; c < lines.cols; ++c) REQUIRE((lines.at<uint8_t>(r, c) == 0 || lines.at<uint8_t>(r, c) == 255));
}

TEST_CASE("sketch net weights: wrong files are reported, naming the file and tensors") {
  std::string path = std::string(SEMM_BINARY_DIR) + "/test_tmp_sketch.safetensors";
  SafetensorsFile f;
  f.tensors["0.weight"] = {{48, 1, 5, 5}, std::vector<float>(48 * 25, 0.f)};
  f.tensors["0.bias"] = {{47}, std::vector<float>(47, 0.f)};
  f.tensors["junk"] = {{1}, {0.f}};
  write_safetensors(path, f);
  try {
    SketchNet::load(path);
    FAIL("loaded a wrong file");
  } catch (const std::exception& e) {
    std::string m = e.what();
    CHECK(m.find(path) != std::string::npos);
    CHECK(m.find("'0.bias' has shape (47)") != std::string::npos);
    CHECK(m.find("missing tensor '44.weight'") != std::string::npos);
    CHECK(m.find("unexpected tensor 'junk'") != std::string::npos);
  }
}
