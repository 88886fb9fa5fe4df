#include "preprocess/map_io.h"

#include "preprocess/fs_util.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfOutputFile.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <stdexcept>

namespace semm::prep {
namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw std::runtime_error(path + ": " + what);
}

std::string size_str(const cv::Mat& m) {
  return std::to_string(m.cols) + "x" + std::to_string(m.rows);
}

const char* depth_name(int depth) {
  switch (depth) {
    case CV_8U: return "8-bit unsigned";
    case CV_8S: return "8-bit signed";
    case CV_16U: return "16-bit unsigned";
    case CV_16S: return "16-bit signed";
    case CV_32S: return "32-bit integer";
    case CV_32F: return "32-bit float";
    case CV_64F: return "64-bit float";
    default: return "unknown depth";
  }
}

cv::Mat imread_checked(const std::string& path) {
  require_file(path);
  cv::Mat m = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (m.empty()) fail(path, "cannot decode image (corrupt or unsupported format)");
  return m;
}

void require_square(const std::string& path, const cv::Mat& m) {
  if (m.rows != m.cols || m.rows == 0) fail(path, "map must be square, got " + size_str(m));
}

cv::Mat resize_area_if_needed(const cv::Mat& m, int side) {
  if (side <= 0 || m.rows == side) return m;
  cv::Mat r;
  cv::resize(m, r, cv::Size(side, side), 0, 0, cv::INTER_AREA);
  return r;
}

void require_single_float(const std::string& path, const cv::Mat& m, const char* what) {
  if (m.empty()) fail(path, std::string("cannot write an empty ") + what);
  if (m.type() != CV_32FC1) fail(path, std::string(what) + " must be CV_32FC1");
}

}  // namespace

std::string file_extension(const std::string& path) {
  const auto slash = path.find_last_of('/');
  const auto dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string e = path.substr(dot);
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return e;
}

float decode_dpmap_value(uint16_t v) { return (float(v) - kDispOffset) / kDispOffset; }

uint16_t encode_dpmap_value(float x, DpmapEncoding enc) {
  double v;
  if (enc == DpmapEncoding::Exact) {
    v = std::nearbyint(double(x) * 32768.0 + 32768.0);
  } else {
    // numpy: float32 arithmetic, then astype(uint16) truncates toward zero.
    v = std::trunc(double((x + 1.0f) * 0.5f * 65535.0f));
  }
  if (!(v >= 0.0)) v = 0.0;  // also maps NaN to 0
  if (v > 65535.0) v = 65535.0;
  return uint16_t(v);
}

cv::Mat read_dpmap_png_u16(const std::string& path, int resize_to) {
  cv::Mat m = imread_checked(path);
  if (m.depth() != CV_16U)
    fail(path, std::string("displacement map must be 16-bit, got ") + depth_name(m.depth()));
  if (m.channels() != 1)
    fail(path, "displacement map must have 1 channel, got " + std::to_string(m.channels()));
  require_square(path, m);
  return resize_area_if_needed(m, resize_to);
}

cv::Mat read_dpmap_png(const std::string& path, int resize_to) {
  cv::Mat v = read_dpmap_png_u16(path, resize_to);
  cv::Mat x(v.size(), CV_32FC1);
  for (int r = 0; r < v.rows; ++r) {
    const uint16_t* s = v.ptr<uint16_t>(r);
    float* d = x.ptr<float>(r);
    for (int c = 0; c < v.cols; ++c) d[c] = decode_dpmap_value(s[c]);
  }
  return x;
}

void write_dpmap_png_u16(const std::string& path, const cv::Mat& v16) {
  if (v16.empty() || v16.type() != CV_16UC1) fail(path, "displacement map to write must be CV_16UC1");
  if (file_extension(path) != ".png") fail(path, "16-bit displacement maps are written as .png");
  write_atomically(path, [&](const std::string& tmp) { return cv::imwrite(tmp, v16); });
}

void write_dpmap_png(const std::string& path, const cv::Mat& x, DpmapEncoding enc) {
  require_single_float(path, x, "displacement map");
  cv::Mat v(x.size(), CV_16UC1);
  for (int r = 0; r < x.rows; ++r) {
    const float* s = x.ptr<float>(r);
    uint16_t* d = v.ptr<uint16_t>(r);
    for (int c = 0; c < x.cols; ++c) d[c] = encode_dpmap_value(s[c], enc);
  }
  write_dpmap_png_u16(path, v);
}

cv::Mat read_exr_channel(const std::string& path, const std::string& channel) {
  require_file(path);
  cv::Mat out;
  try {
    Imf::InputFile file(path.c_str());
    const Imf::Header& h = file.header();
    const Imath::Box2i dw = h.dataWindow();
    const int w = dw.max.x - dw.min.x + 1, ht = dw.max.y - dw.min.y + 1;
    const Imf::Channel* ch = h.channels().findChannel(channel);
    if (!ch) {
      std::string names;
      for (auto it = h.channels().begin(); it != h.channels().end(); ++it)
        names += std::string(names.empty() ? "" : ", ") + it.name();
      fail(path, "no channel '" + channel + "' in EXR (channels: " + (names.empty() ? "none" : names) + ")");
    }
    if (ch->type == Imf::UINT) fail(path, "EXR channel '" + channel + "' is UINT, expected FLOAT or HALF");
    if (ch->xSampling != 1 || ch->ySampling != 1) fail(path, "EXR channel '" + channel + "' is subsampled");
    out.create(ht, w, CV_32FC1);
    Imf::FrameBuffer fb;
    // Slice base is addressed with absolute data-window coordinates.
    char* base = reinterpret_cast<char*>(out.ptr<float>(0)) -
                 (std::ptrdiff_t(dw.min.x) + std::ptrdiff_t(dw.min.y) * w) * std::ptrdiff_t(sizeof(float));
    fb.insert(channel, Imf::Slice(Imf::FLOAT, base, sizeof(float), sizeof(float) * size_t(w)));
    file.setFrameBuffer(fb);
    file.readPixels(dw.min.y, dw.max.y);
  } catch (const std::runtime_error& e) {
    const std::string msg = e.what();
    if (msg.rfind(path + ":", 0) == 0) throw;
    fail(path, std::string("cannot read EXR: ") + msg);
  } catch (const std::exception& e) {
    fail(path, std::string("cannot read EXR: ") + e.what());
  }
  if (!cv::checkRange(out, true)) fail(path, "EXR channel '" + channel + "' contains NaN or Inf");
  return out;
}

void write_exr_channel(const std::string& path, const cv::Mat& values, const std::string& channel) {
  require_single_float(path, values, "EXR map");
  if (file_extension(path) != ".exr") fail(path, "EXR maps are written as .exr");
  if (!cv::checkRange(values, true)) fail(path, "refusing to write NaN or Inf to EXR");
  cv::Mat v = values.isContinuous() ? values : values.clone();
  write_atomically(path, [&](const std::string& tmp) {
    Imf::Header h(v.cols, v.rows);
    h.channels().insert(channel, Imf::Channel(Imf::FLOAT));
    Imf::OutputFile file(tmp.c_str(), h);
    Imf::FrameBuffer fb;
    fb.insert(channel, Imf::Slice(Imf::FLOAT, const_cast<char*>(reinterpret_cast<const char*>(v.ptr<float>(0))),
                                  sizeof(float), sizeof(float) * size_t(v.cols)));
    file.setFrameBuffer(fb);
    file.writePixels(v.rows);
    return true;
  });
}

cv::Mat read_dpmap_exr(const std::string& path, const std::string& channel, int resize_to) {
  cv::Mat phys = read_exr_channel(path, channel);
  require_square(path, phys);
  cv::Mat x;
  phys.convertTo(x, CV_32F, 1.0 / double(kDispScale));
  return resize_area_if_needed(x, resize_to);
}

void write_dpmap_exr(const std::string& path, const cv::Mat& x, const std::string& channel) {
  require_single_float(path, x, "displacement map");
  cv::Mat phys;
  x.convertTo(phys, CV_32F, double(kDispScale));
  write_exr_channel(path, phys, channel);
}

cv::Mat read_dpmap(const std::string& path, int resize_to) {
  const std::string e = file_extension(path);
  if (e == ".png") return read_dpmap_png(path, resize_to);
  if (e == ".exr") return read_dpmap_exr(path, "Y", resize_to);
  fail(path, "unknown displacement map extension '" + e + "' (expected .png or .exr)");
}

void write_dpmap(const std::string& path, const cv::Mat& x, DpmapEncoding enc) {
  const std::string e = file_extension(path);
  if (e == ".png") return write_dpmap_png(path, x, enc);
  if (e == ".exr") return write_dpmap_exr(path, x);
  fail(path, "unknown displacement map extension '" + e + "' (expected .png or .exr)");
}

cv::Mat read_line_map(const std::string& path) {
  cv::Mat m = imread_checked(path);
  if (m.depth() != CV_8U) fail(path, std::string("line map must be 8-bit, got ") + depth_name(m.depth()));
  if (m.channels() == 3) {
    cv::Mat c0;
    cv::extractChannel(m, c0, 0);  // spec §9.5 ToGray keeps channel 0
    m = c0;
  } else if (m.channels() != 1) {
    fail(path, "line map must have 1 or 3 channels, got " + std::to_string(m.channels()));
  }
  require_square(path, m);
  cv::Mat bin;
  cv::compare(m, 0, bin, cv::CMP_NE);  // 255 where non-zero
  return bin;
}

void write_line_map(const std::string& path, const cv::Mat& lines) {
  if (lines.empty() || lines.type() != CV_8UC1) fail(path, "line map to write must be CV_8UC1");
  if (file_extension(path) != ".png") fail(path, "line maps are written as .png");
  cv::Mat bin;
  cv::compare(lines, 0, bin, cv::CMP_NE);
  write_atomically(path, [&](const std::string& tmp) { return cv::imwrite(tmp, bin); });
}

void convert_map(const std::string& in, const std::string& out) {
  const std::string ei = file_extension(in), eo = file_extension(out);
  for (const auto& [p, e] : {std::pair{in, ei}, std::pair{out, eo}})
    if (e != ".png" && e != ".exr") fail(p, "unknown map extension '" + e + "' (expected .png or .exr)");
  if (ei == ".png" && eo == ".png") {  // no float detour: copy the uint16 codes
    write_dpmap_png_u16(out, read_dpmap_png_u16(in, 0));
    return;
  }
  const cv::Mat x = read_dpmap(in, 0);  // native size: conversion never resamples
  write_dpmap(out, x, DpmapEncoding::Exact);
}

}  // namespace semm::prep
