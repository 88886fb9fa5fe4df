// Line map -> truncated distance field (spec §9.5, data/seg_dpmap_dataset.py:get_dt_transforms).
#pragma once

#include <opencv2/core.hpp>

namespace semm::prep {

constexpr double kDfTruncate = 0.05;  // truncation, fraction of the map height
constexpr float kSegMean = 1.0f, kSegStd = 10.0f;

// ToDistanceMap: exact Euclidean distance (pixels) from every non-line pixel to the nearest line
// pixel (0 on lines), divided by the map height. CV_32FC1. An empty line map gives +inf
// everywhere (truncated to t = 1 below; scipy's corner artefact is deliberately not reproduced).
cv::Mat line_distance(const cv::Mat& lines);
// ThresholdNormalize: t = min(d, 0.05) / 0.05 in [0, 1] (1 everywhere for an empty map), then
// INTER_NEAREST to out_size when the map has another size (ResizeIfNeeded).
cv::Mat truncated_distance(const cv::Mat& lines, int out_size = 256);
// The network's channel 0: x_s = (t - 1) / 10 in [-0.1, 0].
cv::Mat distance_field(const cv::Mat& lines, int out_size = 256);
cv::Mat normalize_distance(const cv::Mat& t);  // (t - 1) / 10, float32 arithmetic as torch
cv::Mat denormalize_distance(const cv::Mat& xs);  // inverse: t = x_s * 10 + 1

}  // namespace semm::prep
