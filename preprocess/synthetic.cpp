#include "preprocess/synthetic.h"

#include "preprocess/expressions.h"
#include "preprocess/filter.h"
#include "preprocess/fs_util.h"
#include "preprocess/map_io.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace fs = std::filesystem;

namespace semm::prep {
namespace {

constexpr float kLineVisible = 0.12f;  // a wrinkle deeper than this (in units of x) is a line
constexpr float kDepthUnit = 0.80f;    // x depth of a wrinkle of relative depth 1

uint64_t mix64(uint64_t a, uint64_t b) {  // splitmix-style hash for derived seeds
  uint64_t z = a + 0x9E3779B97F4A7C15ull * (b + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

struct Wrinkle {
  cv::Point2f p0, p1, p2;  // quadratic Bézier control points (UV pixels)
  float depth = 0;         // relative depth (1 = deep fold)
  bool broad = false;      // folds are wider than fine lines
};

// Face region of the 256² FaceScape UV crop (octagon, like the real maps).
const std::vector<cv::Point>& face_polygon() {
  static const std::vector<cv::Point> poly = {{70, 0},    {186, 0},   {248, 70}, {248, 190},
                                               {196, 255}, {60, 255}, {8, 190},  {8, 70}};
  return poly;
}

struct Builder {
  std::mt19937_64& rng;
  std::vector<Wrinkle>& out;
  float u(float a, float b) { return std::uniform_real_distribution<float>(a, b)(rng); }
  // A wrinkle from a to b bending by `bend` pixels; depth = base + gain·activation.
  void add(cv::Point2f a, cv::Point2f b, float bend, float depth, bool broad = false) {
    const cv::Point2f m = 0.5f * (a + b), d = b - a;
    const float len = std::max(1e-3f, std::sqrt(d.dot(d)));
    const cv::Point2f n(-d.y / len, d.x / len);
    out.push_back({a, m + 2.0f * bend * n, b, depth, broad});
  }
};

// All wrinkles of one identity for blendshape weights w (51-d). The identity's random layout is
// drawn from its own seed every time, so each identity keeps its wrinkles across expressions.
std::vector<Wrinkle> build_wrinkles(const SyntheticIdentity& who, const std::array<float, kNumBlendshapes>& w) {
  std::mt19937_64 rng(mix64(who.seed, 1));
  std::vector<Wrinkle> ws;
  Builder B{rng, ws};
  const float agef = std::clamp((who.age - 16) / 52.0f, 0.0f, 1.0f);
  const float amp = 0.6f + 0.8f * agef;  // age deepens
  auto more = [&](int base, int extra) { return base + int(std::lround(extra * agef + B.u(0, 1))); };
  auto mx = [](std::initializer_list<float> v) { return *std::max_element(v.begin(), v.end()); };

  // Structure present in every expression: mouth slit, alar creases, upper eyelids.
  const float mouth_open = mx({w[19], w[40], w[41]});
  B.add({B.u(96, 100), B.u(178, 182)}, {B.u(156, 160), B.u(178, 182)}, B.u(-2, 1) + 3 * (w[30] + w[31]),
        1.0f + 0.3f * mouth_open, true);
  for (int s : {-1, 1}) {
    const float cx = 128 + s * B.u(17, 21);
    B.add({cx, B.u(128, 132)}, {cx + s * B.u(4, 7), B.u(146, 150)}, s * B.u(2, 4), 0.8f, true);
    const float ex = 128 + s * B.u(38, 44), ey = B.u(86, 90);
    B.add({ex - 18, ey + 2}, {ex + 18, ey + 2}, -B.u(3, 5), 0.5f + 0.6f * mx({w[0], w[1]}), false);
    // Under-eye lines: eye closure and smiling.
    B.add({ex - 14, ey + 14}, {ex + 14, ey + 12}, B.u(1, 3), 0.1f * amp + 0.5f * mx({w[0], w[1], w[30], w[31]}));
  }
  // Forehead lines with brow raise (faint and static with age).
  const float brow_up = mx({w[12], w[13]}) + 0.5f * mx({w[16], w[17], w[18]});
  for (int i = 0, n = more(3, 4); i < n; ++i) {
    const float y = 22 + 44.0f * (float(i) + B.u(0.1f, 0.9f)) / float(n), x0 = B.u(60, 110), x1 = B.u(146, 196);
    const float base = B.u(0.05f, 0.25f) * agef, gain = B.u(0.3f, 0.6f);
    if (B.u(0, 1) < 0.4f) {  // broken line
      const float xm = B.u(115, 140);
      B.add({x0, y}, {xm - 4, y + B.u(-2, 2)}, B.u(-3, 3), amp * (base + gain * brow_up));
      B.add({xm + 4, y + B.u(-2, 2)}, {x1, y}, B.u(-3, 3), amp * (base + gain * brow_up));
    } else {
      B.add({x0, y}, {x1, y + B.u(-3, 3)}, B.u(-5, 1), amp * (base + gain * brow_up));
    }
  }
  // Glabella lines with brow lower / anger / sadness.
  const float brow_down = mx({w[14], w[15]}) + 0.2f * mx({w[36], w[37]});
  for (int i = 0, n = more(2, 2); i < n; ++i) {
    const float x = 128 + B.u(-10, 10);
    B.add({x, B.u(58, 64)}, {x + B.u(-3, 3), B.u(78, 86)}, B.u(-2, 2), amp * (0.05f * agef + B.u(0.4f, 0.7f) * brow_down));
  }
  // Crow's feet: radial lines at the outer eye corners.
  const float squint = mx({w[30], w[31]}) + 0.6f * mx({w[49], w[50]}) + 0.5f * mx({w[0], w[1]});
  for (int s : {-1, 1}) {
    const cv::Point2f c(128 + s * B.u(70, 76), B.u(88, 94));
    for (int i = 0, n = more(2, 3); i < n; ++i) {
      const float a = B.u(-0.8f, 0.8f), r0 = B.u(4, 7), r1 = r0 + B.u(10, 18);
      const cv::Point2f dir(s * std::cos(a), std::sin(a));
      B.add(c + r0 * dir, c + r1 * dir, B.u(-1, 1), amp * (0.1f * agef + B.u(0.3f, 0.6f) * squint));
    }
  }
  // Nasolabial folds; one side deepens with jaw / mouth left-right; cheek blowing flattens.
  const float smile = mx({w[30], w[31]}) + 0.5f * mx({w[32], w[33]}) + 0.5f * w[49] + 0.3f * w[19];
  for (int s : {-1, 1}) {
    const float side = s < 0 ? w[21] + w[42] : w[22] + w[43];
    const float d = amp * (0.2f + 0.5f * smile + 0.4f * side) * (1 - 0.6f * w[48]);
    B.add({128 + s * B.u(24, 28), B.u(146, 150)}, {128 + s * B.u(38, 44), B.u(186, 194)}, s * B.u(2, 5), d, true);
  }
  // Lip lines with pucker / funneler / lip roll.
  const float pucker = mx({w[40], w[41], w[28]});
  for (int i = 0, n = more(3, 4); i < n; ++i) {
    const float x = B.u(104, 152);
    const bool upper = B.u(0, 1) < 0.5f;
    const float y0 = upper ? B.u(164, 168) : B.u(188, 192);
    B.add({x, y0}, {x + B.u(-2, 2), y0 + B.u(6, 10)}, B.u(-1, 1), amp * (0.02f + B.u(0.35f, 0.6f) * pucker));
  }
  // Mouth-corner lines with sadness.
  for (int s : {-1, 1})
    B.add({128 + s * B.u(31, 34), B.u(184, 188)}, {128 + s * B.u(34, 40), B.u(198, 206)}, s * B.u(0, 2),
          amp * (0.05f * agef + 0.6f * mx({w[36], w[37]})));
  // Chin dimpling with chin raise: short irregular pits.
  const float chin = w[45] + 0.6f * w[29];
  for (int i = 0, n = more(5, 4); i < n; ++i) {
    const cv::Point2f c(B.u(104, 152), B.u(206, 234));
    const float a = B.u(0, float(CV_PI)), l = B.u(3, 7);
    B.add(c - l * cv::Point2f(std::cos(a), std::sin(a)), c + l * cv::Point2f(std::cos(a), std::sin(a)), B.u(-2, 2),
          amp * 0.6f * chin * B.u(0.5f, 1.0f));
  }
  // Static texture wrinkles all over the face: more and deeper with age.
  for (int i = 0, n = more(45, 40); i < n; ++i) {
    cv::Point2f c(B.u(20, 236), B.u(10, 245));
    if (cv::pointPolygonTest(face_polygon(), c, true) < 8) continue;
    const float a = B.u(0, float(CV_PI)), l = B.u(4, 11);
    const cv::Point2f d(std::cos(a), std::sin(a));
    B.add(c - l * d, c + l * d, B.u(-3, 3), amp * B.u(0.1f, 0.6f));
  }
  return ws;
}

std::vector<cv::Point> bezier_points(const Wrinkle& w, int n = 16) {
  std::vector<cv::Point> pts;
  for (int i = 0; i <= n; ++i) {
    const float t = float(i) / float(n), a = (1 - t) * (1 - t), b = 2 * t * (1 - t), c = t * t;
    const cv::Point2f p = a * w.p0 + b * w.p1 + c * w.p2;
    pts.emplace_back(int(std::lround(p.x)), int(std::lround(p.y)));
  }
  return pts;
}

}  // namespace

SyntheticIdentity synthetic_identity(int index, uint64_t seed) {
  SyntheticIdentity who;
  who.id = std::to_string(index + 1);
  who.seed = mix64(seed, uint64_t(index));
  std::mt19937_64 rng(mix64(who.seed, 0));
  who.age = std::uniform_int_distribution<int>(16, 69)(rng);
  who.gender = std::bernoulli_distribution(0.5)(rng) ? 'm' : 'f';
  return who;
}

SyntheticMap make_synthetic_map(const SyntheticIdentity& who, int expression) {
  const auto& w = blendshape_row51(expression);
  const std::vector<Wrinkle> ws = build_wrinkles(who, w);
  const cv::Size S(kMapSize, kMapSize);
  // Valleys: centre lines drawn with their (tapered) depth, blurred into a Gaussian profile
  // whose peak equals the drawn depth (a blurred 1-px line peaks at 1/(√(2π)σ)).
  cv::Mat fine = cv::Mat::zeros(S, CV_32FC1), broad = fine.clone();
  cv::Mat lines = cv::Mat::zeros(S, CV_8UC1);
  for (const auto& wr : ws) {
    if (wr.depth <= 0.01f) continue;
    const auto pts = bezier_points(wr);
    cv::Mat& canvas = wr.broad ? broad : fine;
    for (size_t i = 0; i + 1 < pts.size(); ++i) {
      const float t = (float(i) + 0.5f) / float(pts.size() - 1);
      const float taper = std::sin(float(CV_PI) * t);  // shallow ends
      cv::line(canvas, pts[i], pts[i + 1], cv::Scalar(wr.depth * (0.3f + 0.7f * taper)), 1, cv::LINE_8);
    }
    if (wr.depth * kDepthUnit >= kLineVisible * 1.0f || wr.broad)
      cv::polylines(lines, pts, false, cv::Scalar(255), 3, cv::LINE_8);
  }
  const float sf = 1.0f, sb = 1.8f;
  cv::GaussianBlur(fine, fine, cv::Size(0, 0), sf);
  cv::GaussianBlur(broad, broad, cv::Size(0, 0), sb);
  // Pores: identity-specific fine noise plus a little per-scan noise.
  std::mt19937_64 rid(mix64(who.seed, 2)), rexp(mix64(who.seed, 100 + uint64_t(expression)));
  cv::Mat pores(S, CV_32FC1), scan(S, CV_32FC1);
  std::normal_distribution<float> N(0.0f, 1.0f);
  for (int k = 0; k < S.area(); ++k) pores.at<float>(k) = N(rid), scan.at<float>(k) = N(rexp);
  cv::GaussianBlur(pores, pores, cv::Size(0, 0), 0.9);
  cv::GaussianBlur(scan, scan, cv::Size(0, 0), 0.7);
  const float age_tex = 0.8f + 0.4f * std::clamp((who.age - 16) / 52.0f, 0.0f, 1.0f);
  cv::Mat raw = 0.12f * age_tex * pores + 0.03f * scan -
                kDepthUnit * (std::sqrt(2 * float(CV_PI)) * sf * fine + std::sqrt(2 * float(CV_PI)) * sb * broad);
  // Same processing as the real data (§10.2), then zero outside the face.
  cv::Mat v(S, CV_16UC1);
  for (int k = 0; k < S.area(); ++k) v.at<uint16_t>(k) = encode_dpmap_value(raw.at<float>(k) / kDispScale);
  cv::Mat f = filter_dpmap(v);
  cv::Mat face = cv::Mat::zeros(S, CV_8UC1);
  cv::fillPoly(face, std::vector<std::vector<cv::Point>>{face_polygon()}, cv::Scalar(255));
  apply_face_mask_u16(f, face);
  SyntheticMap out;
  out.x.create(S, CV_32FC1);
  for (int k = 0; k < S.area(); ++k) out.x.at<float>(k) = decode_dpmap_value(f.at<uint16_t>(k));
  out.lines = lines & face;
  return out;
}

void write_synthetic_dataset(const std::string& root, int n_ids, uint64_t seed) {
  if (n_ids <= 0) throw std::invalid_argument(root + ": number of identities must be > 0");
  std::error_code ec;
  fs::create_directories(root, ec);
  if (ec) throw std::runtime_error(root + ": cannot create folder: " + ec.message());
  std::ostringstream info;
  for (int i = 0; i < n_ids; ++i) {
    const SyntheticIdentity who = synthetic_identity(i, seed);
    info << who.id << ' ' << who.gender << ' ' << who.age << '\n';
    const fs::path base = fs::path(root) / who.id;
    for (const char* sub : {"dpmap", "mask_simp_v6"}) {
      fs::create_directories(base / sub, ec);
      if (ec) throw std::runtime_error((base / sub).string() + ": cannot create folder: " + ec.message());
    }
    for (int e = 0; e < kNumExpressions; ++e) {
      const SyntheticMap m = make_synthetic_map(who, e);
      const std::string name = expression_names()[size_t(e)] + ".png";
      write_dpmap_png((base / "dpmap" / name).string(), m.x);
      write_line_map((base / "mask_simp_v6" / name).string(), m.lines);
    }
  }
  write_text_file((fs::path(root) / "info_list.txt").string(), info.str());
}

}  // namespace semm::prep
