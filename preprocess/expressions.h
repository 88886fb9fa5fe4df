// The 20 FaceScape expressions, their blendshape weights and the age condition (spec §9.1, §9.6).
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "semm/expressions.h"

namespace semm::prep {

using semm::kNumBlendshapes;  // FaceScape blendshapes (0-based)
using semm::kNumExpressions;
constexpr int kExpressionDim = semm::kExpCondDim;  // the model's condition: the non-zero columns
constexpr int kLabelDim = kExpressionDim + 1;  // + normalised age

// "1_neutral" ... "20_brow_lower" (util/facescape_bs.py:exp_list order).
const std::array<std::string, kNumExpressions>& expression_names();
// Index 0..19 of an expression name; throws std::invalid_argument naming it when unknown.
int expression_index(const std::string& name);
bool is_expression_name(const std::string& name);
// Name after a horizontal flip: 5_jaw_left <-> 6_jaw_right, 8_mouth_left <-> 9_mouth_right.
std::string mirrored_expression(const std::string& name);

// util/bs_coeff_reader.py:detail_bs_indices: the 29 kept columns of the 51-d table.
const std::array<int, kExpressionDim>& detail_bs_indices();
// Row e of the 20 × 51 table (util/facescape_bs.py:get_bs_weight(full_bs=True) without the base 1).
const std::array<float, kNumBlendshapes>& blendshape_row51(int expression);
// Row e of the 20 × 29 table used as the condition.
std::array<float, kExpressionDim> blendshape_row29(int expression);
// 51 FaceScape weights -> the 29-d condition (project decision 3).
std::array<float, kExpressionDim> bs51_to_bs29(const std::array<float, kNumBlendshapes>& w51);

// Ages from info_list_v1.3.txt ("id gender age", "-" = unknown).
class AgeTable {
 public:
  AgeTable() = default;
  // Throws naming the file when missing or when a line is malformed.
  static AgeTable load(const std::string& path);
  void set(const std::string& id, int age) { ages_[id] = age; }
  // Age in years, or -1 when unknown / absent.
  int age(const std::string& id) const;
  size_t size() const { return ages_.size(); }
  // (age + N(0,1) - 16) / 52 with a fresh jitter per call; unknown or absent ids -> U(0,1).
  // (The original would read an absent id as age 0; no FaceScape id is absent.)
  float normalized_age(const std::string& id, std::mt19937_64& rng) const;

 private:
  std::map<std::string, int> ages_;
};

// Label row: 29 expression weights + the given normalised age.
std::array<float, kLabelDim> make_label(int expression, float age_norm);

}  // namespace semm::prep
