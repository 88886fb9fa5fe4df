#include "semm/expressions.h"

#include <stdexcept>
#include <utility>

namespace semm {

const std::array<std::string, kNumExpressions>& expression_names() {
  static const std::array<std::string, kNumExpressions> n = {
      "1_neutral",     "2_smile",        "3_mouth_stretch", "4_anger",         "5_jaw_left",
      "6_jaw_right",   "7_jaw_forward",  "8_mouth_left",    "9_mouth_right",   "10_dimpler",
      "11_chin_raiser", "12_lip_puckerer", "13_lip_funneler", "14_sadness",     "15_lip_roll",
      "16_grin",       "17_cheek_blowing", "18_eye_closed",  "19_brow_raiser",  "20_brow_lower"};
  return n;
}

const std::array<int, kExpCondDim>& detail_bs_indices() {
  static const std::array<int, kExpCondDim> i = {0,  1,  12, 13, 14, 15, 16, 17, 18, 19, 21, 22, 23, 28, 29,
                                                 30, 31, 32, 33, 36, 37, 40, 41, 42, 43, 45, 48, 49, 50};
  return i;
}

int expression_index(const std::string& name) {
  const auto& n = expression_names();
  for (int i = 0; i < kNumExpressions; ++i)
    if (n[size_t(i)] == name) return i;
  std::string all;
  for (auto& s : n) all += (all.empty() ? "" : ", ") + s;
  throw std::invalid_argument("unknown expression '" + name + "' (expected one of: " + all + ")");
}

std::vector<float> expression_weights51(int index) {
  using P = std::vector<std::pair<int, float>>;
  static const std::array<P, kNumExpressions> rows = {{
      {},
      {{30, 0.6f}, {31, 0.6f}},
      {{19, 0.7f}},
      {{14, 1.f}, {15, 1.f}, {36, 0.3f}, {37, 0.3f}},
      {{21, 1.f}},
      {{22, 1.f}},
      {{23, 1.f}},
      {{42, 1.f}},
      {{43, 1.f}},
      {{32, 1.f}, {33, 1.f}},
      {{29, 0.6f}, {45, 1.f}},
      {{40, 1.f}},
      {{41, 1.f}},
      {{14, 0.5f}, {15, 0.5f}, {36, 0.8f}, {37, 0.8f}},
      {{19, 0.23f}, {28, 0.8f}, {29, 0.6f}},
      {{30, 0.5f}, {31, 0.5f}, {45, 1.f}, {49, 1.f}, {50, 1.f}},
      {{48, 1.f}},
      {{0, 1.f}, {1, 1.f}},
      {{12, 0.8f}, {13, 0.8f}, {16, 0.4f}, {17, 0.4f}, {18, 0.4f}},
      {{14, 1.f}, {15, 1.f}},
  }};
  if (index < 0 || index >= kNumExpressions) throw std::out_of_range("expression index " + std::to_string(index));
  std::vector<float> w(kNumBlendshapes, 0.f);
  for (auto [k, v] : rows[size_t(index)]) w[size_t(k)] = v;
  return w;
}

std::vector<float> weights51_to_29(const std::vector<float>& w51) {
  if (w51.size() != kNumBlendshapes)
    throw std::invalid_argument("expected 51 FaceScape blendshape weights, got " + std::to_string(w51.size()));
  std::vector<float> w;
  for (int i : detail_bs_indices()) w.push_back(w51[size_t(i)]);
  return w;
}

std::vector<float> expression_weights29(int index) { return weights51_to_29(expression_weights51(index)); }

int expression_of_weights(const float* w29) {
  for (int e = 0; e < kNumExpressions; ++e) {
    auto row = expression_weights29(e);
    bool same = true;
    for (int k = 0; k < kExpCondDim && same; ++k) same = row[size_t(k)] == w29[k];
    if (same) return e;
  }
  return -1;
}

std::string mirror_expression(const std::string& name) {
  if (name == "5_jaw_left") return "6_jaw_right";
  if (name == "6_jaw_right") return "5_jaw_left";
  if (name == "8_mouth_left") return "9_mouth_right";
  if (name == "9_mouth_right") return "8_mouth_left";
  expression_index(name);  // validates
  return name;
}

}  // namespace semm
