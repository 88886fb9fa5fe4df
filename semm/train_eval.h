// Held-out evaluation of a model during training: reconstruction L1 of the displacement channel
// and F1 (1 px) of the wrinkle lines extracted from the reconstruction against the truth.
#pragma once
#include <opencv2/core.hpp>

#include <string>
#include <vector>

#include "semm/model.h"

namespace semm {

struct HeldOutSample {
  cv::Mat x;      // CV_32F displacement in [-1, 1)
  cv::Mat lines;  // CV_8U ground-truth line map (255 = line)
};

struct EvalResult {
  double l1_disp = 0;  // mean |rec_d - x_d|
  double f1_1px = 0;   // lines of the reconstruction vs the truth
  int n = 0;
};

// n_ids synthetic identities the training set does not contain (seed differs), all 20 expressions.
std::vector<HeldOutSample> synthetic_heldout(int n_ids, uint64_t seed);
// The weights with fixed noise maps of their own, so evaluating never draws from the training
// noise streams (evaluate, df_in_range_fraction and sample_sheet use it).
Model with_eval_noise(const Model& trained);
// Both use the weights with fixed noise maps of their own (the training noise streams are untouched).
EvalResult evaluate(const Model& m, const std::vector<HeldOutSample>& samples);
// Share of the distance-field output strictly inside (-0.1, 0) on x (B, 2, 256, 256): the rest is
// clamped (spec §8.3) and passes no gradient to the DF losses. At initialisation it depends on
// the seed (ToRGB sums N(0,1) weights over positive activations, so the channel's mean has a
// random sign); semm train reports it.
double df_in_range_fraction(const Model& m, const Tensor& x);
// (1, 2, 256, 256) network input of a displacement map and its line map (§9.4, §9.5).
Tensor network_input(const cv::Mat& x, const cv::Mat& lines);

// Sample sheet: input | reconstruction | expression edits | ages 20 / 45 / 65, as shaded renders.
cv::Mat sample_sheet(const Model& m, const HeldOutSample& s);

}  // namespace semm
