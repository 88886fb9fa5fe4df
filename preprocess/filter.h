// Detail filtering of displacement maps (spec §10.2) and the test-time face mask (§11.1).
#pragma once

#include <opencv2/core.hpp>

#include <string>

namespace semm::prep {

// detail_shape_process/utils.py:filter_dpmap, with OpenCV's own functions for bit parity:
// INTER_AREA to 256², scale_disp, bilateral (d=7, σc=2, σs=0.6), high-pass against
// GaussianBlur 11×11 σ=10, rescale_disp with the original's truncating uint16 cast.
// Input: CV_16UC1 of any size. Output: CV_16UC1 256×256.
cv::Mat filter_dpmap(const cv::Mat& dpmap_u16);

// Face-region mask (predef/front_mask_inverted.png, 255 = face), resized to `size` with
// INTER_LINEAR as the evaluators do. CV_8UC1. Throws naming the file when unreadable.
cv::Mat load_face_mask(const std::string& mask_path, cv::Size size);
// Sets v = 32768 (zero displacement) where mask == 0. In place; uint16 codes (CV_16UC1).
void apply_face_mask_u16(cv::Mat& dpmap_u16, const cv::Mat& mask);
// Same on decoded x (CV_32FC1): x = 0 where mask == 0.
void apply_face_mask(cv::Mat& x, const cv::Mat& mask);

}  // namespace semm::prep
