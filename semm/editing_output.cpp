#include "semm/editing_output.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfOutputFile.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <unistd.h>

#include "preprocess/fs_util.h"

namespace fs = std::filesystem;

namespace semm::edit {

// ---- OutputSet --------------------------------------------------------------------------------

OutputSet::~OutputSet() {
  if (committed_) return;
  std::error_code ec;
  for (const auto& t : temps_) fs::remove(t, ec);
  for (auto it = created_dirs_.rbegin(); it != created_dirs_.rend(); ++it) fs::remove(*it, ec);  // only if empty
}

void OutputSet::make_dir(const std::string& dir) {
  std::error_code ec;
  if (fs::is_directory(dir, ec)) return;
  if (fs::exists(dir, ec)) throw std::runtime_error(dir + ": exists and is not a folder");
  std::vector<fs::path> missing;
  for (fs::path p = fs::absolute(dir); !p.empty() && !fs::exists(p, ec); p = p.parent_path()) {
    missing.push_back(p);
    if (p == p.parent_path()) break;
  }
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error(dir + ": cannot create folder: " + ec.message());
  for (auto it = missing.rbegin(); it != missing.rend(); ++it) created_dirs_.push_back(it->string());
}

std::string OutputSet::stage(const std::string& final_path) {
  static std::atomic<unsigned> counter{0};
  if (std::find(finals_.begin(), finals_.end(), final_path) != finals_.end())
    throw std::runtime_error(final_path + ": the same output file is written twice");
  const fs::path target(final_path);
  fs::path dir = target.parent_path();
  if (dir.empty()) dir = ".";
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw std::runtime_error(final_path + ": output folder " + dir.string() + " does not exist");
  const fs::path tmp = dir / ("." + target.stem().string() + ".partial" + std::to_string(::getpid()) + "_" +
                              std::to_string(counter++) + target.extension().string());
  finals_.push_back(final_path);
  temps_.push_back(tmp.string());
  return tmp.string();
}

void OutputSet::commit() {
  for (size_t i = 0; i < temps_.size(); ++i) {
    std::error_code ec;
    fs::rename(temps_[i], finals_[i], ec);
    if (ec) throw std::runtime_error(finals_[i] + ": cannot rename the temporary file into place: " + ec.message());
  }
  committed_ = true;
}

// ---- maps -------------------------------------------------------------------------------------

void write_map(const std::string& path, const cv::Mat& disp, const cv::Mat& df, prep::DpmapEncoding enc) {
  const std::string e = prep::file_extension(path);
  if (e == ".png") return prep::write_dpmap_png(path, disp, enc);
  if (e != ".exr") throw std::runtime_error(path + ": unknown map extension '" + e + "' (expected .png or .exr)");
  if (disp.type() != CV_32FC1 || (!df.empty() && (df.type() != CV_32FC1 || df.size() != disp.size())))
    throw std::invalid_argument(path + ": maps must be CV_32FC1 of one size");
  cv::Mat phys;
  disp.convertTo(phys, CV_32F, double(prep::kDispScale));
  cv::Mat dfc = df.empty() ? df : df.clone();
  if (!cv::checkRange(phys, true) || (!dfc.empty() && !cv::checkRange(dfc, true)))
    throw std::runtime_error(path + ": refusing to write NaN or Inf to EXR");
  prep::write_atomically(path, [&](const std::string& tmp) {
    Imf::Header h(phys.cols, phys.rows);
    h.channels().insert("Y", Imf::Channel(Imf::FLOAT));
    if (!dfc.empty()) h.channels().insert("DF", Imf::Channel(Imf::FLOAT));
    Imf::OutputFile file(tmp.c_str(), h);
    Imf::FrameBuffer fb;
    const size_t row = sizeof(float) * size_t(phys.cols);
    fb.insert("Y", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(phys.ptr<float>(0)), sizeof(float), row));
    if (!dfc.empty()) fb.insert("DF", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(dfc.ptr<float>(0)), sizeof(float), row));
    file.setFrameBuffer(fb);
    file.writePixels(phys.rows);
    return true;
  });
}

cv::Mat read_exr(const std::string& path, const std::string& channel) { return prep::read_exr_channel(path, channel); }

// ---- animations -------------------------------------------------------------------------------

namespace {

void put16(std::vector<uint8_t>& b, int v) {
  b.push_back(uint8_t(v & 255));
  b.push_back(uint8_t((v >> 8) & 255));
}

// LZW-compressed image data of 8-bit palette indices (GIF variant: LSB-first codes, 255-byte
// sub-blocks). The code-size schedule follows the common gif.h encoder.
void lzw_encode(std::vector<uint8_t>& out, const std::vector<uint8_t>& idx) {
  const int clear = 256, eoi = 257;
  std::vector<int> dict(4096 * 256, -1);
  int code_size = 9, max_code = eoi;
  std::vector<uint8_t> bytes;
  uint32_t acc = 0;
  int nbits = 0;
  auto emit = [&](int code) {
    acc |= uint32_t(code) << nbits;
    nbits += code_size;
    while (nbits >= 8) {
      bytes.push_back(uint8_t(acc & 255));
      acc >>= 8;
      nbits -= 8;
    }
  };
  emit(clear);
  int prefix = idx[0];
  for (size_t i = 1; i < idx.size(); ++i) {
    const int p = idx[i];
    int& slot = dict[size_t(prefix) * 256 + size_t(p)];
    if (slot >= 0) {
      prefix = slot;
      continue;
    }
    emit(prefix);
    slot = ++max_code;
    if (max_code >= (1 << code_size)) ++code_size;
    if (max_code == 4095) {
      emit(clear);
      std::fill(dict.begin(), dict.end(), -1);
      code_size = 9;
      max_code = eoi;
    }
    prefix = p;
  }
  emit(prefix);
  emit(eoi);
  if (nbits > 0) bytes.push_back(uint8_t(acc & 255));
  out.push_back(8);  // minimum code size
  for (size_t i = 0; i < bytes.size(); i += 255) {
    const size_t n = std::min<size_t>(255, bytes.size() - i);
    out.push_back(uint8_t(n));
    out.insert(out.end(), bytes.begin() + long(i), bytes.begin() + long(i + n));
  }
  out.push_back(0);
}

// 256-colour palette by k-means over a deterministic sample of all frames.
cv::Mat gif_palette(const std::vector<cv::Mat>& frames) {
  std::vector<cv::Vec3f> s;
  const size_t total = frames.size() * frames[0].total(), step = std::max<size_t>(1, total / 40000);
  size_t k = 0;
  for (const auto& f : frames)
    for (int r = 0; r < f.rows; ++r)
      for (int c = 0; c < f.cols; ++c, ++k)
        if (k % step == 0) {
          const cv::Vec3b p = f.at<cv::Vec3b>(r, c);
          s.emplace_back(p[0], p[1], p[2]);
        }
  cv::Mat data(int(s.size()), 3, CV_32F, s.data()), labels, centers;
  const int K = std::min<int>(256, int(s.size()));
  cv::setRNGSeed(12345);  // deterministic palette: the same frames give the same file
  cv::kmeans(data, K, labels, cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 8, 0.5), 1,
             cv::KMEANS_PP_CENTERS, centers);
  cv::Mat pal(256, 3, CV_8U, cv::Scalar(0));
  for (int i = 0; i < K; ++i)
    for (int c = 0; c < 3; ++c) pal.at<uint8_t>(i, c) = cv::saturate_cast<uint8_t>(centers.at<float>(i, c));
  return pal;  // rows: B, G, R
}

}  // namespace

void write_gif(const std::string& path, const std::vector<cv::Mat>& frames, double fps) {
  if (frames.empty()) throw std::invalid_argument(path + ": no frames");
  for (const auto& f : frames)
    if (f.type() != CV_8UC3 || f.size() != frames[0].size()) throw std::invalid_argument(path + ": frames must be 8-bit BGR of one size");
  const int W = frames[0].cols, H = frames[0].rows;
  if (W > 65535 || H > 65535) throw std::invalid_argument(path + ": frames too large for GIF");
  const cv::Mat pal = gif_palette(frames);
  std::vector<int> cache(32 * 32 * 32, -1);  // 5-bit colour cube -> nearest palette entry
  auto nearest = [&](const cv::Vec3b& p) {
    int& c = cache[size_t((p[0] >> 3) << 10 | (p[1] >> 3) << 5 | (p[2] >> 3))];
    if (c >= 0) return c;
    int best = 0, bd = 1 << 30;
    for (int i = 0; i < 256; ++i) {
      int d = 0;
      for (int ch = 0; ch < 3; ++ch) {
        const int e = int(pal.at<uint8_t>(i, ch)) - (int(p[ch] & 0xF8) | 4);
        d += e * e;
      }
      if (d < bd) bd = d, best = i;
    }
    return c = best;
  };
  std::vector<uint8_t> b = {'G', 'I', 'F', '8', '9', 'a'};
  put16(b, W);
  put16(b, H);
  b.insert(b.end(), {0xF7, 0, 0});  // global 256-colour table
  for (int i = 0; i < 256; ++i) b.insert(b.end(), {pal.at<uint8_t>(i, 2), pal.at<uint8_t>(i, 1), pal.at<uint8_t>(i, 0)});
  const uint8_t loop[] = {0x21, 0xFF, 0x0B, 'N', 'E', 'T', 'S', 'C', 'A', 'P', 'E', '2', '.', '0', 3, 1, 0, 0, 0};
  b.insert(b.end(), loop, loop + sizeof(loop));
  const int delay = std::max(2, int(std::lround(100.0 / std::max(fps, 0.1))));
  std::vector<uint8_t> idx(size_t(W) * H);
  for (const auto& f : frames) {
    b.insert(b.end(), {0x21, 0xF9, 4, 0x04});  // graphic control: disposal "do not dispose"
    put16(b, delay);
    b.insert(b.end(), {0, 0});
    b.push_back(0x2C);
    put16(b, 0);
    put16(b, 0);
    put16(b, W);
    put16(b, H);
    b.push_back(0);
    for (int r = 0; r < H; ++r)
      for (int c = 0; c < W; ++c) idx[size_t(r) * W + c] = uint8_t(nearest(f.at<cv::Vec3b>(r, c)));
    lzw_encode(b, idx);
  }
  b.push_back(0x3B);
  prep::write_atomically(path, [&](const std::string& tmp) {
    FILE* fp = std::fopen(tmp.c_str(), "wb");
    if (!fp) return false;
    const bool ok = std::fwrite(b.data(), 1, b.size(), fp) == b.size();
    return std::fclose(fp) == 0 && ok;
  });
}

void write_animation(const std::string& path, const std::vector<cv::Mat>& frames, double fps) {
  const std::string e = prep::file_extension(path);
  if (e == ".gif") return write_gif(path, frames, fps);
  if (e != ".avi" && e != ".mp4") throw std::runtime_error(path + ": unknown animation extension '" + e + "' (expected .gif, .avi or .mp4)");
  if (frames.empty()) throw std::invalid_argument(path + ": no frames");
  prep::write_atomically(path, [&](const std::string& tmp) {
    const int fourcc = e == ".avi" ? cv::VideoWriter::fourcc('M', 'J', 'P', 'G') : cv::VideoWriter::fourcc('m', 'p', '4', 'v');
    cv::VideoWriter w(tmp, cv::CAP_FFMPEG, fourcc, fps, frames[0].size(), true);
    if (!w.isOpened()) throw std::runtime_error("this OpenCV build cannot write " + e + " video (try .gif or .avi)");
    for (const auto& f : frames) w.write(f);
    w.release();
    std::error_code ec;
    return fs::file_size(tmp, ec) > 0;
  });
}

}  // namespace semm::edit
