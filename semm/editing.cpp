#include "semm/editing.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "host/autograd.h"
#include "host/ops.h"
#include "preprocess/distance_field.h"
#include "preprocess/filter.h"
#include "preprocess/map_io.h"
#include "semm/expressions.h"

namespace fs = std::filesystem;

namespace semm::edit {

// ---- input ------------------------------------------------------------------------------------

std::string resolve_face_mask(const InputOptions& opt) {
  if (opt.mask == "none") return "";
  if (opt.mask != "auto") {
    std::error_code ec;
    if (!fs::is_regular_file(opt.mask, ec)) throw std::runtime_error(opt.mask + ": face mask not found");
    return opt.mask;
  }
  if (!opt.lines.empty()) return "";  // training pipeline: the given line map belongs to the unmasked map
  std::vector<std::string> candidates;
  if (const char* p = std::getenv("SEMM_PREDEF")) candidates.push_back((fs::path(p) / "front_mask_inverted.png").string());
  candidates.push_back("predef/front_mask_inverted.png");
  candidates.push_back("../shared/data/predef/front_mask_inverted.png");
  for (const auto& c : candidates) {
    std::error_code ec;
    if (fs::is_regular_file(c, ec)) return c;
  }
  return "";
}

cv::Mat read_input_map(const std::string& path) {
  const std::string e = prep::file_extension(path);
  if (e != ".png" && e != ".exr")
    throw std::runtime_error(path + ": unknown displacement map extension '" + e + "' (expected .png or .exr)");
  // map_io checks existence, bit depth (16-bit PNG), channels and squareness, naming the file.
  cv::Mat x = prep::read_dpmap(path, 0);
  if (x.rows < prep::kMapSize)
    throw std::runtime_error(path + ": map is " + std::to_string(x.cols) + "x" + std::to_string(x.rows) +
                             ", expected at least 256x256");
  // ResizeIfNeeded (INTER_AREA on the stored values, spec §9.4), as map_io does it
  if (x.rows != prep::kMapSize) x = prep::read_dpmap(path, prep::kMapSize);
  return x;
}

PreparedInput prepare_maps(const cv::Mat& disp, const cv::Mat& lines, const prep::LineExtractParams& extract) {
  PreparedInput in;
  in.disp = disp.clone();
  in.lines = lines.empty() ? prep::extract_lines(in.disp, extract) : lines.clone();
  if (in.lines.rows != prep::kMapSize || in.lines.cols != prep::kMapSize) {  // ResizeIfNeeded: INTER_NEAREST
    cv::Mat r;
    cv::resize(in.lines, r, cv::Size(prep::kMapSize, prep::kMapSize), 0, 0, cv::INTER_NEAREST);
    in.lines = r;
  }
  in.df = prep::distance_field(in.lines, prep::kMapSize);
  return in;
}

PreparedInput prepare_input(const std::string& map_path, const InputOptions& opt) {
  cv::Mat x = read_input_map(map_path);
  const std::string mask = resolve_face_mask(opt);
  if (!mask.empty()) prep::apply_face_mask(x, prep::load_face_mask(mask, x.size()));
  cv::Mat lines;
  if (!opt.lines.empty()) {
    lines = prep::read_line_map(opt.lines);
    if (lines.rows != lines.cols) throw std::runtime_error(opt.lines + ": line map must be square");
  }
  PreparedInput in = prepare_maps(x, lines, opt.extract);
  in.mask_path = mask;
  return in;
}

// ---- model ------------------------------------------------------------------------------------

Model load_model(const ModelOptions& opt) {
  if (opt.checkpoint.empty()) throw std::runtime_error("no checkpoint given (--checkpoint FILE.safetensors)");
  std::error_code ec;
  if (!fs::is_regular_file(opt.checkpoint, ec)) throw std::runtime_error(opt.checkpoint + ": checkpoint not found");
  Model m = Model::load(opt.checkpoint);
  if (!opt.noise.empty()) {
    if (!fs::is_regular_file(opt.noise, ec)) throw std::runtime_error(opt.noise + ": noise file not found");
    m.load_noise(opt.noise);
  } else {
    m.set_fixed_noise(opt.noise_seed);
  }
  return m;
}

// ---- latents ----------------------------------------------------------------------------------

HostLatent HostLatent::from(const Latent& z) {
  HostLatent h;
  h.batch = int(z.sp.dim(0));
  h.sp_shape = z.sp.shape();
  h.gl_shape = z.gl.shape();
  h.sp_shape[0] = h.gl_shape[0] = 1;
  h.sp = z.sp.to_host();
  h.gl = z.gl.to_host();
  return h;
}

Latent HostLatent::to_device() const {
  Shape s = sp_shape, g = gl_shape;
  s[0] = g[0] = batch;
  return {Tensor::from_host(sp, s), Tensor::from_host(gl, g)};
}

HostLatent HostLatent::sample(int i) const {
  if (i < 0 || i >= batch) throw std::out_of_range("latent sample " + std::to_string(i) + " of " + std::to_string(batch));
  HostLatent h = *this;
  const size_t ns = sp.size() / size_t(batch), ng = gl.size() / size_t(batch);
  h.batch = 1;
  h.sp.assign(sp.begin() + long(ns) * i, sp.begin() + long(ns) * (i + 1));
  h.gl.assign(gl.begin() + long(ng) * i, gl.begin() + long(ng) * (i + 1));
  return h;
}

HostLatent HostLatent::concat(const std::vector<HostLatent>& zs) {
  if (zs.empty()) return {};
  HostLatent h = zs[0];
  h.batch = 0;
  h.sp.clear();
  h.gl.clear();
  for (const auto& z : zs) {
    h.batch += z.batch;
    h.sp.insert(h.sp.end(), z.sp.begin(), z.sp.end());
    h.gl.insert(h.gl.end(), z.gl.begin(), z.gl.end());
  }
  return h;
}

Latent encode(const Model& m, const std::vector<PreparedInput>& inputs) {
  const int S = prep::kMapSize;
  const size_t plane = size_t(S) * S;
  std::vector<float> x(inputs.size() * 2 * plane);
  for (size_t b = 0; b < inputs.size(); ++b) {
    for (int c = 0; c < 2; ++c) {
      cv::Mat src = c == 0 ? inputs[b].df : inputs[b].disp;
      if (src.type() != CV_32FC1 || src.rows != S || src.cols != S)
        throw std::invalid_argument("encode: input maps must be 256x256 float");
      cv::Mat cont = src.isContinuous() ? src : src.clone();
      std::copy(cont.ptr<float>(0), cont.ptr<float>(0) + plane, x.begin() + long((b * 2 + size_t(c)) * plane));
    }
  }
  NoGrad ng;
  return m.encode_host(x, int(inputs.size()));
}

std::vector<DecodedMap> decode(const Model& m, const Latent& z, int chunk) {
  NoGrad ng;
  const int64_t B = z.sp.dim(0);
  const int S = m.config().crop_size;
  std::vector<DecodedMap> out;
  for (int64_t b0 = 0; b0 < B; b0 += chunk) {
    const int64_t n = std::min<int64_t>(chunk, B - b0);
    Latent part = (b0 == 0 && n == B) ? z : Latent{ops::narrow(z.sp, 0, b0, n), ops::narrow(z.gl, 0, b0, n)};
    std::vector<float> y = m.decode(part).to_host();
    const size_t plane = size_t(S) * S;
    for (int64_t i = 0; i < n; ++i) {
      DecodedMap d;
      d.df = cv::Mat(S, S, CV_32FC1, y.data() + (size_t(i) * 2 + 0) * plane).clone();
      d.disp = cv::Mat(S, S, CV_32FC1, y.data() + (size_t(i) * 2 + 1) * plane).clone();
      out.push_back(std::move(d));
    }
  }
  return out;
}

// ---- edits ------------------------------------------------------------------------------------

void validate(const LatentEdit& e) {
  if (!e.expression.empty() && !e.weights.empty())
    throw std::invalid_argument("give either an expression name or expression weights, not both");
  if (!e.expression.empty()) expression_index(e.expression);  // throws listing the valid names
  if (!e.weights.empty() && e.weights.size() != size_t(kExpCondDim) && e.weights.size() != size_t(kNumBlendshapes))
    throw std::invalid_argument("expression weights: expected 29 (model) or 51 (FaceScape) values, got " +
                                std::to_string(e.weights.size()));
  if (e.has_age() && (e.age_years < float(kMinAgeYears) || e.age_years > float(kMaxAgeYears)))
    throw std::invalid_argument("age " + std::to_string(int(e.age_years)) + " is outside the trained range " +
                                std::to_string(kMinAgeYears) + ".." + std::to_string(kMaxAgeYears) + " years");
}

std::vector<float> expression_condition(const LatentEdit& e) {
  validate(e);
  if (!e.expression.empty()) return expression_weights29(expression_index(e.expression));
  if (e.weights.size() == size_t(kNumBlendshapes)) return weights51_to_29(e.weights);
  return e.weights;
}

Latent apply_edit(const Model& m, const Latent& z, const LatentEdit& e) {
  validate(e);
  NoGrad ng;
  Latent out = z;
  if (e.has_expression()) out = m.transform_expression(out, expression_condition(e));
  if (e.has_age()) out = m.transform_age(out, e.age_years, AgeUnit::Years);
  return out;
}

Latent key_expressions(const Model& m, const Latent& z) {
  NoGrad ng;
  HostLatent h = HostLatent::from(z);
  std::vector<HostLatent> rep;
  std::vector<float> labels;
  for (int b = 0; b < h.batch; ++b)
    for (int k = 0; k < kNumExpressions; ++k) {
      rep.push_back(h.sample(b));
      auto w = expression_weights29(k);
      labels.insert(labels.end(), w.begin(), w.end());
    }
  const int64_t B = int64_t(rep.size());
  return m.transform_expression(HostLatent::concat(rep).to_device(), Tensor::from_host(labels, {B, kExpCondDim}));
}

static void require_frames(int frames) {
  if (frames < 2 || frames > 100000) throw std::invalid_argument("--frames must be 2..100000, got " + std::to_string(frames));
}

Latent interpolate_expression(const Model& m, const Latent& z, const std::vector<float>& w29, int frames) {
  require_frames(frames);
  NoGrad ng;
  HostLatent a = HostLatent::from(z), e = HostLatent::from(m.transform_expression(z, w29));
  std::vector<HostLatent> seq;
  for (int i = 0; i < frames; ++i) {
    const float r = float(i) / float(frames - 1);
    HostLatent f = a;  // torch.lerp: a + r * (e - a)
    for (size_t k = 0; k < f.sp.size(); ++k) f.sp[k] = a.sp[k] + r * (e.sp[k] - a.sp[k]);
    for (size_t k = 0; k < f.gl.size(); ++k) f.gl[k] = a.gl[k] + r * (e.gl[k] - a.gl[k]);
    seq.push_back(std::move(f));
  }
  return HostLatent::concat(seq).to_device();
}

Latent age_progression(const Model& m, const Latent& z, int frames) {
  require_frames(frames);
  NoGrad ng;
  HostLatent h = HostLatent::from(z);
  std::vector<HostLatent> rep(size_t(frames), h);
  std::vector<float> ages;
  for (int i = 0; i < frames; ++i) ages.push_back(float(i) / float(frames - 1));
  return m.transform_age(HostLatent::concat(rep).to_device(), Tensor::from_host(ages, {int64_t(frames), 1}));
}

BlendshapeClip read_clip(const std::string& path, bool use_fs_pro, int max_frames) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot open blendshape clip");
  BlendshapeClip clip;
  std::string line;
  int lineno = 0;
  while (std::getline(f, line)) {
    ++lineno;
    std::istringstream in(line);
    std::string tok;
    bool found = false;
    while (in >> tok)
      if (tok == "C") {
        found = true;
        break;
      }
    if (!found) {
      if (line.find_first_not_of(" \t\r") == std::string::npos) continue;  // blank line
      throw std::runtime_error(path + ":" + std::to_string(lineno) + ": no 'C <n> <weights>' block");
    }
    int n = 0;
    if (!(in >> n) || n != kNumBlendshapes)
      throw std::runtime_error(path + ":" + std::to_string(lineno) + ": expected 'C 51', got a count of " + std::to_string(n));
    std::vector<float> w(static_cast<size_t>(n), 0.f);
    for (int i = 0; i < n; ++i)
      if (!(in >> w[size_t(i)]))
        throw std::runtime_error(path + ":" + std::to_string(lineno) + ": expected 51 weights after 'C 51'");
    if (use_fs_pro) {  // util/bs_coeff_reader.py with use_fs_pro=True
      w[2] /= 10.f;
      w[3] /= 10.f;
      for (int i : {30, 31, 34, 35, 19}) w[size_t(i)] *= 0.8f;
    }
    clip.frames.push_back(std::move(w));
  }
  if (clip.frames.empty()) throw std::runtime_error(path + ": blendshape clip has no frames");
  if (max_frames < 0) {  // the original's per-clip frame ranges
    const std::string stem = fs::path(path).stem().string();
    if (stem == "1") max_frames = 420;
    else if (stem == "2") max_frames = 270;
    else if (stem == "3") max_frames = 240;
  }
  if (max_frames >= 0 && size_t(max_frames) < clip.frames.size()) clip.frames.resize(size_t(max_frames));
  return clip;
}

Latent animate(const Model& m, const Latent& z, const BlendshapeClip& clip) {
  NoGrad ng;
  HostLatent h = HostLatent::from(z);
  std::vector<HostLatent> rep(clip.frames.size(), h);
  std::vector<float> labels;
  for (const auto& w : clip.frames) {
    auto w29 = weights51_to_29(w);
    labels.insert(labels.end(), w29.begin(), w29.end());
  }
  const int64_t B = int64_t(clip.frames.size());
  return m.transform_expression(HostLatent::concat(rep).to_device(), Tensor::from_host(labels, {B, kExpCondDim}));
}

static cv::Mat stroke_mask(const cv::Mat& m, const cv::Size& size, const std::string& name) {
  if (m.empty()) return cv::Mat::zeros(size, CV_8UC1);
  if (m.size() != size)
    throw std::invalid_argument(name + ": stroke mask is " + std::to_string(m.cols) + "x" + std::to_string(m.rows) +
                                ", the line map is " + std::to_string(size.width) + "x" + std::to_string(size.height));
  cv::Mat g;
  if (m.channels() == 1) g = m;
  else if (m.channels() == 4) cv::cvtColor(m, g, cv::COLOR_BGRA2GRAY);
  else cv::cvtColor(m, g, cv::COLOR_BGR2GRAY);
  return g != 0;
}

cv::Mat edit_line_map(const cv::Mat& lines, const cv::Mat& draw, const cv::Mat& erase, const std::string& draw_name,
                      const std::string& erase_name) {
  cv::Mat d = stroke_mask(draw, lines.size(), draw_name), e = stroke_mask(erase, lines.size(), erase_name);
  cv::Mat out = (lines != 0) | d;
  out.setTo(0, e);
  return out;
}

PreparedInput with_lines(const PreparedInput& in, const cv::Mat& new_lines) {
  PreparedInput out = prepare_maps(in.disp, new_lines);
  out.mask_path = in.mask_path;
  return out;
}

}  // namespace semm::edit
