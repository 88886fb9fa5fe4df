// Reading and writing displacement maps and wrinkle-line maps (spec §9.1, §9.4, §9.5).
//
// Conventions (FaceScape / original SEMM):
//  * 16-bit PNG displacement: v = uint16, 32768 = no displacement, x = (v - 32768) / 32768.
//  * Physical displacement along the normal = x * 0.914 (FaceScape mesh units). OpenEXR maps
//    store this physical value as 32-bit float, channel "Y" by default.
//  * 8-bit line maps: 255 = line, 0 = background (any non-zero value counts as line on read).
//
// Every reader throws std::runtime_error("<path>: <problem>"). Every writer writes a temporary
// file in the destination folder and renames it, so a failed write leaves nothing half-written.
#pragma once

#include <opencv2/core.hpp>

#include <string>

namespace semm::prep {

constexpr int kMapSize = 256;            // network resolution (spec §12)
constexpr float kDispScale = 0.914f;     // physical displacement = x * kDispScale
constexpr float kDispOffset = 32768.0f;  // uint16 code of zero displacement

// How x is turned back into uint16.
//  Exact:    v = round(x * 32768 + 32768), clamped. The exact inverse of the reader: reading a PNG
//            and writing it again gives identical uint16 values (the original's formula does not:
//            uint16((x+1)*0.5*65535) = v - v/65536 truncated = v - 1 for every v > 0).
//  Original: v = uint16((x + 1) * 0.5 * 65535), truncating, clamped to [0, 65535]
//            (evaluation/scan_image_editing_evaluator.py:dpmap_normalize), for parity with the
//            original's written outputs.
enum class DpmapEncoding { Exact, Original };

// uint16 code <-> x. decode is exact in float32.
float decode_dpmap_value(uint16_t v);
uint16_t encode_dpmap_value(float x, DpmapEncoding enc = DpmapEncoding::Exact);

// Raw 16-bit displacement PNG, CV_16UC1, checked (exists, 16-bit, 1 channel, square).
// When resize_to > 0 and the side differs, resized with INTER_AREA (spec §9.4 ResizeIfNeeded).
cv::Mat read_dpmap_png_u16(const std::string& path, int resize_to = kMapSize);
// Decoded displacement x (CV_32FC1) from a 16-bit PNG.
cv::Mat read_dpmap_png(const std::string& path, int resize_to = kMapSize);
// x (CV_32FC1) -> 16-bit PNG.
void write_dpmap_png(const std::string& path, const cv::Mat& x,
                     DpmapEncoding enc = DpmapEncoding::Exact);
void write_dpmap_png_u16(const std::string& path, const cv::Mat& v16);

// x from a float OpenEXR map holding the physical displacement x * 0.914 in `channel`.
// Rejects missing channel, non-square maps, NaN/Inf. Resized with INTER_AREA like the PNG path.
cv::Mat read_dpmap_exr(const std::string& path, const std::string& channel = "Y",
                       int resize_to = kMapSize);
// Writes x * 0.914 as a 32-bit float single-channel EXR (channel `channel`).
void write_dpmap_exr(const std::string& path, const cv::Mat& x, const std::string& channel = "Y");

// Generic float EXR I/O (no scaling), for distance fields and debugging.
cv::Mat read_exr_channel(const std::string& path, const std::string& channel = "Y");
void write_exr_channel(const std::string& path, const cv::Mat& values, const std::string& channel = "Y");

// By extension: .png (16-bit) or .exr. Returns x (CV_32FC1).
cv::Mat read_dpmap(const std::string& path, int resize_to = kMapSize);
void write_dpmap(const std::string& path, const cv::Mat& x, DpmapEncoding enc = DpmapEncoding::Exact);

// 8-bit line map (1 channel, or 3 channels of which channel 0 is used as in spec §9.5), square,
// returned as CV_8UC1 with values {0, 255} at its native size (the distance field handles resizing).
cv::Mat read_line_map(const std::string& path);
// Writes a 0/255 CV_8UC1 line map (non-zero -> 255).
void write_line_map(const std::string& path, const cv::Mat& lines);

// PNG <-> EXR conversion by extension; lossless (PNG->EXR->PNG reproduces the uint16 values).
void convert_map(const std::string& in, const std::string& out);

// Lower-case extension including the dot ("" when none).
std::string file_extension(const std::string& path);

}  // namespace semm::prep
