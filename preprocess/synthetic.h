// Seeded synthetic wrinkle dataset in the FaceScape layout, so that demos, examples and tests run
// without a download.
//
// Each identity has its own skin texture (pores: fine noise), its own static wrinkles and its own
// instances of the expression-driven wrinkle groups; the groups are driven by the 51 FaceScape
// blendshape weights of the expression (spec §9.6): forehead lines <- brow raise (12, 13, 16–18),
// glabella lines <- brow lower / anger (14, 15), crow's feet <- smile / grin / eye closed
// (30, 31, 49, 50, 0, 1), nasolabial folds <- smile, grin, dimpler, mouth / jaw left–right
// (one side), cheek blow flattens them (48), lip lines <- pucker, funneler, lip roll (40, 41, 28),
// chin dimpling <- chin raise (45, 29), mouth-corner lines <- sadness (36, 37), eyelid / under-eye
// lines <- eye closed. Age (16–69) deepens the wrinkles and adds more of them.
// Positions follow the 256² UV crop of FaceScape (forehead rows ~20–65, eyes ~90, nose ~140,
// mouth ~180, chin ~220; image left = the face's left, so 5_jaw_left deepens the left fold).
// Maps go through the same filter_dpmap as the real data; outside the face polygon x = 0.
// The line map is the ground-truth centre line of every visible wrinkle, drawn 3 px wide.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <string>

namespace semm::prep {

struct SyntheticIdentity {
  std::string id;      // "1", "2", ... (index + 1)
  int age = 30;        // years, 16..69
  char gender = 'f';
  uint64_t seed = 0;   // per-identity seed derived from the dataset seed
};

struct SyntheticMap {
  cv::Mat x;      // decoded displacement, CV_32FC1 256², exactly representable as 16-bit PNG
  cv::Mat lines;  // CV_8UC1 256², 255 = wrinkle centre line (3 px stroke)
};

SyntheticIdentity synthetic_identity(int index, uint64_t seed);
// In-memory generation of one identity / expression (0..19); deterministic.
SyntheticMap make_synthetic_map(const SyntheticIdentity& who, int expression);

// Writes n_ids identities × 20 expressions as <root>/<id>/dpmap/<k>_<name>.png (16-bit),
// <root>/<id>/mask_simp_v6/<k>_<name>.png and <root>/info_list.txt ("id gender age").
// root is created when missing. Throws naming the path on failure.
void write_synthetic_dataset(const std::string& root, int n_ids, uint64_t seed);

}  // namespace semm::prep
