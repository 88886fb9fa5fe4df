// FaceScape's 20 key expressions and their blendshape weights (spec §9.6): the fixed 20 x 51
// table, the 29 columns the model uses (detail_bs_indices), name lookup and left/right mirroring.
#pragma once
#include <array>
#include <string>
#include <vector>

namespace semm {

constexpr int kNumExpressions = 20;
constexpr int kNumBlendshapes = 51;
constexpr int kExpCondDim = 29;

const std::array<std::string, kNumExpressions>& expression_names();
const std::array<int, kExpCondDim>& detail_bs_indices();
// Index 0..19 of "2_smile" etc.; throws std::invalid_argument listing the valid names.
int expression_index(const std::string& name);
std::vector<float> expression_weights51(int index);
std::vector<float> expression_weights29(int index);
std::vector<float> weights51_to_29(const std::vector<float>& w51);  // throws unless 51 values
// Index of the row that equals w29 exactly (the discriminator's lookup), or -1.
int expression_of_weights(const float* w29);
// The expression seen in a horizontally flipped map: 5_jaw_left <-> 6_jaw_right, 8 <-> 9.
std::string mirror_expression(const std::string& name);

}  // namespace semm
