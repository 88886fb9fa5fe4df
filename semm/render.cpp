#include "semm/render.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace semm::render {
namespace {

constexpr float kDispScale = 0.914f;  // physical displacement = x * 0.914 (spec §9.4)

void require_map(const cv::Mat& x, const char* what) {
  if (x.empty() || x.type() != CV_32FC1) throw std::invalid_argument(std::string(what) + ": expected a CV_32FC1 displacement map");
}

cv::Vec3f unit(cv::Vec3f v) {
  const float n = std::sqrt(v.dot(v));
  return n > 0 ? v / n : cv::Vec3f(0, 0, 1);
}

cv::Mat upscaled(const cv::Mat& x, int upscale) {
  if (upscale <= 1) return x;
  cv::Mat r;
  cv::resize(x, r, cv::Size(x.cols * upscale, x.rows * upscale), 0, 0, cv::INTER_CUBIC);
  return r;
}

}  // namespace

cv::Mat displacement_normals(const cv::Mat& x_disp, float strength, float pixel_size) {
  require_map(x_disp, "displacement_normals");
  const int H = x_disp.rows, W = x_disp.cols;
  const float k = kDispScale * strength / pixel_size;  // height per pixel step, in pixel units
  cv::Mat n(H, W, CV_32FC3);
  for (int r = 0; r < H; ++r) {
    const float* up = x_disp.ptr<float>(std::max(r - 1, 0));
    const float* dn = x_disp.ptr<float>(std::min(r + 1, H - 1));
    const float* row = x_disp.ptr<float>(r);
    const float dy = float(std::min(r + 1, H - 1) - std::max(r - 1, 0));
    cv::Vec3f* out = n.ptr<cv::Vec3f>(r);
    for (int c = 0; c < W; ++c) {
      const int c0 = std::max(c - 1, 0), c1 = std::min(c + 1, W - 1);
      const float hx = dy > 0 && c1 > c0 ? k * (row[c1] - row[c0]) / float(c1 - c0) : 0.f;
      const float hy = dy > 0 ? k * (dn[c] - up[c]) / dy : 0.f;
      out[c] = unit({-hx, -hy, 1.f});
    }
  }
  return n;
}

cv::Mat render_shaded(const cv::Mat& x_disp, const RenderOptions& opt) {
  require_map(x_disp, "render_shaded");
  const int up = std::max(opt.upscale, 1);
  cv::Mat n = displacement_normals(upscaled(x_disp, up), opt.strength, opt.pixel_size / float(up));
  cv::Mat albedo;
  if (!opt.albedo_map.empty()) {
    cv::Mat a = to_bgr8(opt.albedo_map);
    cv::resize(a, albedo, n.size(), 0, 0, cv::INTER_LINEAR);
    albedo.convertTo(albedo, CV_32FC3, 1.0 / 255);
  }
  const cv::Vec3f key = unit(opt.key_dir), fill = unit(opt.fill_dir);
  cv::Mat out(n.size(), CV_8UC3);
  for (int r = 0; r < n.rows; ++r) {
    const cv::Vec3f* nr = n.ptr<cv::Vec3f>(r);
    cv::Vec3b* o = out.ptr<cv::Vec3b>(r);
    for (int c = 0; c < n.cols; ++c) {
      const float shade =
          opt.ambient + opt.key * std::max(0.f, nr[c].dot(key)) + opt.fill * std::max(0.f, nr[c].dot(fill));
      const cv::Vec3f a = albedo.empty() ? opt.albedo : albedo.at<cv::Vec3f>(r, c);
      for (int ch = 0; ch < 3; ++ch) o[c][ch] = cv::saturate_cast<uchar>(255.f * a[ch] * shade);
    }
  }
  return out;
}

cv::Mat render_normals(const cv::Mat& x_disp, const RenderOptions& opt) {
  require_map(x_disp, "render_normals");
  const int up = std::max(opt.upscale, 1);
  cv::Mat n = displacement_normals(upscaled(x_disp, up), opt.strength, opt.pixel_size / float(up));
  cv::Mat out(n.size(), CV_8UC3);
  for (int r = 0; r < n.rows; ++r) {
    const cv::Vec3f* nr = n.ptr<cv::Vec3f>(r);
    cv::Vec3b* o = out.ptr<cv::Vec3b>(r);
    for (int c = 0; c < n.cols; ++c) {
      const cv::Vec3f v = nr[c];  // image y points down; the normal map's G is y up
      o[c] = {cv::saturate_cast<uchar>(127.5f * (v[2] + 1.f)), cv::saturate_cast<uchar>(127.5f * (1.f - v[1])),
              cv::saturate_cast<uchar>(127.5f * (v[0] + 1.f))};
    }
  }
  return out;
}

cv::Mat displacement_to_u8(const cv::Mat& x_disp) {
  cv::Mat u;
  x_disp.convertTo(u, CV_8U, 127.5, 127.5);  // saturating: (x + 1) / 2 * 255 clipped
  return u;
}

cv::Mat overlay_lines(const cv::Mat& bgr, const cv::Mat& lines, const cv::Scalar& color, double alpha) {
  cv::Mat out = to_bgr8(bgr).clone();
  if (lines.empty()) return out;
  cv::Mat l;
  cv::resize(lines, l, out.size(), 0, 0, cv::INTER_NEAREST);
  cv::Mat tint(out.size(), CV_8UC3, color), mixed;
  cv::addWeighted(out, 1.0 - alpha, tint, alpha, 0.0, mixed);
  mixed.copyTo(out, l != 0);
  return out;
}

cv::Mat to_bgr8(const cv::Mat& img) {
  if (img.empty()) throw std::invalid_argument("to_bgr8: empty image");
  cv::Mat m = img;
  if (m.depth() == CV_32F || m.depth() == CV_64F) {
    cv::Mat f;
    m.convertTo(f, CV_32F);
    if (f.channels() != 1) throw std::invalid_argument("to_bgr8: float images must have one channel");
    m = displacement_to_u8(f);
  } else if (m.depth() == CV_16U) {
    m.convertTo(m, CV_8U, 1.0 / 257);
  } else if (m.depth() != CV_8U) {
    throw std::invalid_argument("to_bgr8: unsupported image depth");
  }
  cv::Mat out;
  if (m.channels() == 1) cv::cvtColor(m, out, cv::COLOR_GRAY2BGR);
  else if (m.channels() == 4) cv::cvtColor(m, out, cv::COLOR_BGRA2BGR);
  else out = m;
  return out;
}

cv::Mat make_sheet(const std::vector<cv::Mat>& images, const std::vector<std::string>& labels, int cols) {
  if (images.empty()) throw std::invalid_argument("make_sheet: no images");
  cols = std::max(1, std::min(cols, int(images.size())));
  const int rows = (int(images.size()) + cols - 1) / cols;
  const int th = to_bgr8(images[0]).rows;
  std::vector<cv::Mat> tiles;
  int tw = 0;
  for (const auto& im : images) {
    cv::Mat b = to_bgr8(im), r;
    const int w = std::max(1, int(std::lround(double(b.cols) * th / b.rows)));
    cv::resize(b, r, cv::Size(w, th), 0, 0, b.rows > th ? cv::INTER_AREA : cv::INTER_NEAREST);
    tw = std::max(tw, w);
    tiles.push_back(r);
  }
  const double font = std::max(0.35, th / 600.0);
  const int strip = int(std::lround(24 * font / 0.45)), gap = 4;
  cv::Mat sheet(rows * (th + strip + gap) + gap, cols * (tw + gap) + gap, CV_8UC3, cv::Scalar(32, 32, 32));
  for (size_t i = 0; i < tiles.size(); ++i) {
    const int x = gap + int(i % size_t(cols)) * (tw + gap), y = gap + int(i / size_t(cols)) * (th + strip + gap);
    tiles[i].copyTo(sheet(cv::Rect(x, y + strip, tiles[i].cols, th)));
    if (i < labels.size() && !labels[i].empty())
      cv::putText(sheet, labels[i], {x + 3, y + strip - 6}, cv::FONT_HERSHEY_SIMPLEX, font, {235, 235, 235}, 1,
                  cv::LINE_AA);
  }
  return sheet;
}

}  // namespace semm::render
