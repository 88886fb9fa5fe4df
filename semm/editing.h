// Inference and editing paths of SEMM (spec §11): the test-time input pipeline, reconstruction,
// expression / age edits, interpolation, blendshape animation, age progression and wrinkle-line
// editing, as library calls on host images (cv::Mat) and latents. semm/editing_job.h runs a whole
// `semm <command>` (inputs, edits, every output file) from one struct.
//
// Input pipeline (spec §11.1, §9.4, §9.5), in this order:
//  1. read the map (16-bit PNG or EXR; square; INTER_AREA to 256² when larger, as ResizeIfNeeded);
//  2. face mask (front_mask_inverted.png, INTER_LINEAR to the map size, x = 0 outside the face):
//     InputOptions::mask = "auto" (default) uses it only when NO line map is given and the file is
//     found ($SEMM_PREDEF, ./predef, ../shared/data/predef); "none" never; a path always.
//     With --lines and "auto" the map is left unmasked: that is the training pipeline (§9.4/§9.5)
//     that produced the golden fixtures, and a given line map belongs to the unmasked map;
//  3. line map: the given file, else prep::extract_lines on the (masked) map;
//  4. distance field x_s = (t - 1) / 10 (prep::distance_field);
//  5. x = cat([x_s, x_d]) -> E.
#pragma once

#include <opencv2/core.hpp>

#include <string>
#include <vector>

#include "preprocess/line_extract.h"
#include "semm/model.h"

namespace semm::edit {

constexpr int kMinAgeYears = 16, kMaxAgeYears = 68;

// ---- input ------------------------------------------------------------------------------------
struct InputOptions {
  std::string lines;          // line map (8-bit PNG, 255 = line); empty = extract
  std::string mask = "auto";  // "auto" | "none" | path to front_mask_inverted.png
  prep::LineExtractParams extract;
};

// A network input on the host: all CV_32FC1 256² except lines (CV_8UC1 0/255).
struct PreparedInput {
  cv::Mat disp;           // x_d in [-1, 1) after the face mask
  cv::Mat lines;          // the line map that made df
  cv::Mat df;             // x_s in [-0.1, 0]
  std::string mask_path;  // the face mask used ("" = none)
};

// The face mask file the options select ("" = none). Throws naming the file when a given path
// does not exist.
std::string resolve_face_mask(const InputOptions& opt);
// Reads a displacement map: 16-bit PNG or EXR, square (else "<path>: ... expected a square map"),
// INTER_AREA-resized to 256² when another size. Errors name the file.
cv::Mat read_input_map(const std::string& path);
// Steps 1-4 above.
PreparedInput prepare_input(const std::string& map_path, const InputOptions& opt);
// Steps 3-4 on maps already in memory (lines empty = extract); no mask.
PreparedInput prepare_maps(const cv::Mat& disp, const cv::Mat& lines = cv::Mat(),
                           const prep::LineExtractParams& extract = {});

// ---- model ------------------------------------------------------------------------------------
struct ModelOptions {
  std::string checkpoint;   // semm safetensors checkpoint (Model::load)
  std::string noise;        // fixed noise maps (Model::save_noise format); empty = from noise_seed
  uint64_t noise_seed = 0;  // so the same edit twice is bit-identical
};
// Loads the checkpoint and fixes G's noise. Errors name the file.
Model load_model(const ModelOptions& opt);

// ---- latents ----------------------------------------------------------------------------------
// Host copies of a batch of latents: sp (B, 8, r, r) and gl (B, gc), row-major.
struct HostLatent {
  int batch = 0;
  Shape sp_shape, gl_shape;  // of ONE sample, with a leading 1
  std::vector<float> sp, gl;
  static HostLatent from(const Latent& z);
  Latent to_device() const;
  HostLatent sample(int i) const;
  static HostLatent concat(const std::vector<HostLatent>& zs);
};

// (B inputs) -> their latents, batched.
Latent encode(const Model& m, const std::vector<PreparedInput>& inputs);

// One output map: displacement and distance channel of G's output, CV_32FC1 256².
struct DecodedMap {
  cv::Mat disp, df;
};
// Decodes a batch in chunks of at most `chunk` samples (bounded memory for long sequences).
std::vector<DecodedMap> decode(const Model& m, const Latent& z, int chunk = 8);

// ---- edits ------------------------------------------------------------------------------------
// A composable edit of one latent: line-map changes are applied before encoding (edit_line_map);
// then the expression (a key expression or 29 / 51 FaceScape weights), then the age.
struct LatentEdit {
  std::string expression;      // one of the 20 names, or empty
  std::vector<float> weights;  // 29 or 51 values, or empty (exclusive with expression)
  float age_years = -1.f;      // 16..68, or < 0 = no age edit
  bool has_expression() const { return !expression.empty() || !weights.empty(); }
  bool has_age() const { return age_years >= 0.f; }
  bool empty() const { return !has_expression() && !has_age(); }
};
// Checks names, weight counts and the age range (std::invalid_argument with a clear message).
void validate(const LatentEdit& e);
// The 29-d model condition of an edit's expression part.
std::vector<float> expression_condition(const LatentEdit& e);
Latent apply_edit(const Model& m, const Latent& z, const LatentEdit& e);

// All 20 key expressions of every sample (spec §11.3): batch B*20, sample-major.
Latent key_expressions(const Model& m, const Latent& z);
// frames z_i = lerp(z, T_exp(z, w29), i / (n - 1)) on sp and gl (spec §11.4); z has batch 1.
Latent interpolate_expression(const Model& m, const Latent& z, const std::vector<float>& w29, int frames);
// frames z_i = T_age(z, i / (n - 1)) (spec §11.7, direct mode); z has batch 1.
Latent age_progression(const Model& m, const Latent& z, int frames);

// FaceScape blendshape clip (spec §11.5): per frame the 51 weights after the token "C 51".
struct BlendshapeClip {
  std::vector<std::vector<float>> frames;  // 51 weights each
};
// Parses a clip; errors name the file and line. use_fs_pro applies w[2:4] /= 10 and
// w[30, 31, 34, 35, 19] *= 0.8. Clips named 1.txt / 2.txt / 3.txt keep frames 0..419 / 0..269 /
// 0..239 as the original does (max_frames < 0); max_frames >= 0 keeps that many.
BlendshapeClip read_clip(const std::string& path, bool use_fs_pro = true, int max_frames = -1);
// One latent per clip frame: T_exp(z, w51 -> 29).
Latent animate(const Model& m, const Latent& z, const BlendshapeClip& clip);

// Wrinkle-line edit (spec §11.8): lines | draw, minus erase (erase wins). Masks are 8-bit
// single-channel or colour images of the line map's size; any non-zero pixel counts. Throws
// "<path>: stroke mask is WxH, the line map is 256x256" (path names the mask) on a size mismatch.
cv::Mat edit_line_map(const cv::Mat& lines, const cv::Mat& draw, const cv::Mat& erase,
                      const std::string& draw_name = "draw mask", const std::string& erase_name = "erase mask");
// The edited line map's distance field with the ORIGINAL displacement (no re-extraction).
PreparedInput with_lines(const PreparedInput& in, const cv::Mat& new_lines);

}  // namespace semm::edit
