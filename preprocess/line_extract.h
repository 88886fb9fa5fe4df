// Classical wrinkle-line extraction: replaces the sketch-simplification network of spec §10.3,
// whose weights are not available (project decision 4).
//
// The original feeds the network a denoised "pencil" image of the valleys. We compute exactly
// that image and replace the network by a component filter tuned against its outputs:
//  1. d = x / |mean(x[x < 0])|  (scale-free: the mean valley depth becomes 1);
//  2. darkness g = clip(-0.23·d, 0, 1) as uint8, cv::fastNlMeansDenoising(h=20, 7, 21)
//     (both exactly as dpmap2seg; NL-means removes pores but keeps long valleys);
//  3. candidate line pixels: darkness > low;
//  4. keep an 8-connected candidate piece only when its mass Σ(darkness − low) ≥ min_mass and it
//     has ≥ min_area pixels (small or faint pieces are skin texture; the network drops them).
// The strokes come out ≈ 2.7 px wide and ≈ 10 % of the pixels, like mask_simp_v6.
// A Hessian (multi-scale valley + non-maximum suppression + hysteresis) variant was tried and
// was worse on the tuning identities (F1@1 0.82, DF error 0.098).
#pragma once

#include <opencv2/core.hpp>

namespace semm::prep {

struct LineExtractParams {
  float pencil_scale = 0.23f;  // darkness = clip(-scale·d, 0, 1) (sketch/model_mse.py scale_factor)
  float nlm_h = 20.0f;         // cv::fastNlMeansDenoising strength, template 7, search 21
  float low = 0.20f;           // darkness threshold of candidate pixels
  float min_mass = 2.0f;       // Σ(darkness − low) over a piece
  int min_area = 3;            // pixels of a piece
};

// x: decoded displacement (CV_32FC1, any size). Returns CV_8UC1, 255 = line.
cv::Mat extract_lines(const cv::Mat& x, const LineExtractParams& p = {});

// Step 1–2: the denoised darkness in [0, 1] (CV_32FC1), 1 = deepest valley.
cv::Mat valley_darkness(const cv::Mat& x, const LineExtractParams& p = {});

// Steps 3–4 on a darkness map.
cv::Mat select_line_pieces(const cv::Mat& darkness, const LineExtractParams& p = {});

// Baseline of the evaluation: (x − GaussianBlur(x, σ)) < −k·std(x − GaussianBlur(x, σ)).
cv::Mat threshold_lines(const cv::Mat& x, float k_std = 1.0f, float sigma = 3.0f);

}  // namespace semm::prep
