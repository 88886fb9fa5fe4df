// Map I/O, filtering, face mask, distance field (with golden parity) and the file commands.
#include "preprocess/commands.h"
#include "preprocess/distance_field.h"
#include "preprocess/filter.h"
#include "preprocess/map_io.h"
#include "test_util.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfOutputFile.h>
#include <doctest/doctest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <unistd.h>

namespace fs = std::filesystem;
using namespace semm::prep;

namespace {

struct TempDir : semm::test::TempDir {
  TempDir() : semm::test::TempDir("semm_prep_io") {}
};

// Asserts that f throws std::runtime_error whose message contains `path` and `what`.
template <class F>
void check_error(F&& f, const std::string& path, const std::string& what) {
  try {
    f();
    FAIL("no exception for " << path);
  } catch (const std::runtime_error& e) {
    const std::string msg = e.what();
    CHECK_MESSAGE(msg.find(path) != std::string::npos, msg);
    CHECK_MESSAGE(msg.find(what) != std::string::npos, msg);
  }
}

cv::Mat all_uint16_values() {  // 256x256 holding every uint16 value once
  cv::Mat v(256, 256, CV_16UC1);
  for (int k = 0; k < 65536; ++k) v.at<uint16_t>(k) = uint16_t(k);
  return v;
}

bool equal_u16(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::countNonZero(a != b) == 0;
}

std::vector<float> load_f32(const std::string& file, size_t n) {
  std::vector<float> v(n);
  std::ifstream f(file, std::ios::binary);
  f.read(reinterpret_cast<char*>(v.data()), std::streamsize(n * sizeof(float)));
  REQUIRE_MESSAGE(bool(f), "short fixture " << file);
  return v;
}

double max_abs_diff(const cv::Mat& m, const std::vector<float>& ref, size_t offset = 0) {
  double e = 0;
  for (int k = 0; k < int(m.total()); ++k) e = std::max(e, std::abs(double(m.at<float>(k)) - ref[offset + size_t(k)]));
  return e;
}

}  // namespace

TEST_CASE("displacement value encodings") {
  CHECK(decode_dpmap_value(32768) == 0.0f);
  CHECK(decode_dpmap_value(0) == -1.0f);
  CHECK(decode_dpmap_value(49152) == 0.5f);
  // The original's formula uint16((x+1)*0.5*65535): 32767 at x = 0, and v - 1 for a decoded v.
  CHECK(encode_dpmap_value(0.0f, DpmapEncoding::Original) == 32767);
  CHECK(encode_dpmap_value(decode_dpmap_value(40000), DpmapEncoding::Original) == 39999);
  CHECK(encode_dpmap_value(5.0f, DpmapEncoding::Original) == 65535);  // clamped
  CHECK(encode_dpmap_value(-3.0f, DpmapEncoding::Original) == 0);
  // Exact is the inverse of the decoder for every code.
  int mismatches = 0;
  for (int v = 0; v < 65536; ++v) mismatches += encode_dpmap_value(decode_dpmap_value(uint16_t(v))) != v;
  CHECK(mismatches == 0);
}

TEST_CASE("16-bit PNG and EXR round trips are lossless") {
  TempDir d;
  const cv::Mat v = all_uint16_values();
  write_dpmap_png_u16(d / "a.png", v);
  CHECK(equal_u16(read_dpmap_png_u16(d / "a.png"), v));
  // read x, write x again: identical codes
  write_dpmap_png(d / "b.png", read_dpmap_png(d / "a.png"));
  CHECK(equal_u16(read_dpmap_png_u16(d / "b.png"), v));
  // PNG -> EXR -> PNG
  convert_map(d / "a.png", d / "a.exr");
  convert_map(d / "a.exr", d / "c.png");
  CHECK(equal_u16(read_dpmap_png_u16(d / "c.png"), v));
  // EXR holds the physical displacement x * 0.914
  const cv::Mat phys = read_exr_channel(d / "a.exr", "Y");
  CHECK(phys.at<float>(0) == doctest::Approx(-0.914f).epsilon(1e-6));
  CHECK(phys.at<float>(32768) == 0.0f);
  CHECK(phys.at<float>(49152) == doctest::Approx(0.457f).epsilon(1e-6));
  // named channel
  write_exr_channel(d / "named.exr", phys, "disp");
  const cv::Mat x2 = read_dpmap_exr(d / "named.exr", "disp", 0);
  CHECK(cv::norm(x2, read_dpmap_png(d / "a.png"), cv::NORM_INF) < 1e-6);
  check_error([&] { read_dpmap_exr(d / "named.exr", "Y"); }, d / "named.exr", "no channel 'Y'");
  // only the final files remain (temporary files were renamed)
  CHECK(d.count() == 5);
}

TEST_CASE("line map round trip and 3-channel input") {
  TempDir d;
  cv::Mat l = cv::Mat::zeros(256, 256, CV_8UC1);
  cv::line(l, {10, 10}, {200, 100}, cv::Scalar(255), 3);
  write_line_map(d / "l.png", l);
  CHECK(cv::countNonZero(read_line_map(d / "l.png") != l) == 0);
  cv::Mat rgb;
  cv::Mat chans[3] = {l, cv::Mat::zeros(l.size(), CV_8UC1), cv::Mat::zeros(l.size(), CV_8UC1)};
  cv::merge(chans, 3, rgb);
  cv::imwrite(d / "rgb.png", rgb);  // BGR on disk: channel 0 holds the lines
  CHECK(cv::countNonZero(read_line_map(d / "rgb.png") != l) == 0);
}

TEST_CASE("readers reject bad files naming them") {
  TempDir d;
  check_error([&] { read_dpmap_png(d / "missing.png"); }, d / "missing.png", "not found");
  check_error([&] { read_line_map(d / "missing.png"); }, d / "missing.png", "not found");
  check_error([&] { read_dpmap_exr(d / "missing.exr"); }, d / "missing.exr", "not found");
  cv::imwrite(d / "u8.png", cv::Mat(256, 256, CV_8UC1, cv::Scalar(7)));
  check_error([&] { read_dpmap_png(d / "u8.png"); }, d / "u8.png", "16-bit");
  cv::imwrite(d / "rgb16.png", cv::Mat(256, 256, CV_16UC3, cv::Scalar(1, 2, 3)));
  check_error([&] { read_dpmap_png(d / "rgb16.png"); }, d / "rgb16.png", "1 channel");
  cv::imwrite(d / "rect.png", cv::Mat(255, 256, CV_16UC1, cv::Scalar(32768)));
  check_error([&] { read_dpmap_png(d / "rect.png"); }, d / "rect.png", "square");
  cv::imwrite(d / "l16.png", cv::Mat(256, 256, CV_16UC1, cv::Scalar(1)));
  check_error([&] { read_line_map(d / "l16.png"); }, d / "l16.png", "8-bit");
  { std::ofstream(d / "junk.png") << "not a png"; }
  check_error([&] { read_dpmap_png(d / "junk.png"); }, d / "junk.png", "cannot decode");
  { std::ofstream(d / "junk.exr") << "not an exr"; }
  check_error([&] { read_dpmap_exr(d / "junk.exr"); }, d / "junk.exr", "cannot read EXR");
  check_error([&] { read_dpmap(d / "x.tiff"); }, d / "x.tiff", "extension");
  // NaN in an EXR, written with OpenEXR directly (our writer refuses NaN)
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
    std::vector<float> px(64 * 64, 0.1f);
    px[100] = bad;
    Imf::Header h(64, 64);
    h.channels().insert("Y", Imf::Channel(Imf::FLOAT));
    {
      Imf::OutputFile f((d / "nan.exr").c_str(), h);
      Imf::FrameBuffer fb;
      fb.insert("Y", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(px.data()), sizeof(float), 64 * sizeof(float)));
      f.setFrameBuffer(fb);
      f.writePixels(64);
    }
    check_error([&] { read_dpmap_exr(d / "nan.exr"); }, d / "nan.exr", "NaN or Inf");
  }
}

TEST_CASE("writers leave nothing half-written") {
  TempDir d;
  const cv::Mat x(256, 256, CV_32FC1, cv::Scalar(0.1f));
  check_error([&] { write_dpmap_png(d / "no/such/dir/a.png", x); }, d / "no/such/dir/a.png", "does not exist");
  cv::Mat nan = x.clone();
  nan.at<float>(5) = std::numeric_limits<float>::quiet_NaN();
  check_error([&] { write_dpmap_exr(d / "n.exr", nan); }, d / "n.exr", "NaN");
  check_error([&] { write_line_map(d / "l.jpg", cv::Mat::zeros(4, 4, CV_8UC1)); }, d / "l.jpg", ".png");
  CHECK(d.count() == 0);
}

TEST_CASE("maps of another size are resized with INTER_AREA (spec 9.4)") {
  TempDir d;
  cv::Mat big(512, 512, CV_16UC1);
  cv::randu(big, 30000, 36000);
  cv::imwrite(d / "big.png", big);
  cv::Mat expect;
  cv::resize(big, expect, {256, 256}, 0, 0, cv::INTER_AREA);
  CHECK(equal_u16(read_dpmap_png_u16(d / "big.png"), expect));
  CHECK(read_dpmap_png_u16(d / "big.png", 0).rows == 512);
}

TEST_CASE("filter_dpmap removes low frequencies and keeps narrow valleys") {
  cv::Mat ramp(256, 256, CV_16UC1), valley(256, 256, CV_16UC1, cv::Scalar(32768));
  for (int r = 0; r < 256; ++r)
    for (int c = 0; c < 256; ++c) ramp.at<uint16_t>(r, c) = uint16_t(30000 + 20 * c + 5 * r);
  const cv::Mat f = filter_dpmap(ramp);
  REQUIRE(f.type() == CV_16UC1);
  // A linear ramp is fully low-frequency: inside (away from the reflect borders) only the
  // truncating cast remains, so the codes are 32767 or 32768.
  double mn, mx;
  cv::minMaxLoc(f(cv::Rect(8, 8, 240, 240)), &mn, &mx);
  CHECK(mn >= 32767);
  CHECK(mx <= 32768);
  cv::line(valley, {40, 128}, {216, 128}, cv::Scalar(32768 - 3000), 1);
  const cv::Mat g = filter_dpmap(valley);
  const int centre = 32768 - g.at<uint16_t>(128, 128);
  // bilateral ≈ Gaussian σ 0.6 keeps ~44 % + 2 × 11 % across a 1-px line, minus 1/11 of the box.
  CHECK(centre > 1500);
  CHECK(centre < 2200);
  // 1024² input is reduced by INTER_AREA first
  CHECK(filter_dpmap(cv::Mat(1024, 1024, CV_16UC1, cv::Scalar(32768))).rows == 256);
}

TEST_CASE("filter_dpmap on real, already filtered maps changes them only slightly") {
  SEMM_REQUIRE_SHARED("filter_dpmap on the sample");
  const std::string root = semm::test::shared_dir() + "/data/facescape_sample/";
  double rel = 0;
  int n = 0;
  for (const char* id : {"212", "340", "527"}) {
    const cv::Mat v = read_dpmap_png_u16(root + id + "/dpmap/2_smile.png");
    cv::Mat a, b;
    v.convertTo(a, CV_32F);
    filter_dpmap(v).convertTo(b, CV_32F);
    rel += cv::norm(a, b, cv::NORM_L2) / cv::norm(a - 32768.0, cv::NORM_L2);
    ++n;
  }
  MESSAGE("relative change of a re-filtered real map: " << rel / n);
  // Measured 0.30: the second pass only re-applies the σ 0.6 blur and an 11-px high-pass.
  CHECK(rel / n < 0.35);
}

TEST_CASE("face mask (spec 9.7, 11.1)") {
  SEMM_REQUIRE_SHARED("face mask");
  const std::string mpath = semm::test::shared_dir() + "/data/predef/front_mask_inverted.png";
  const cv::Mat mask = load_face_mask(mpath, {256, 256});
  REQUIRE(mask.size() == cv::Size(256, 256));
  // front_mask.png has 25.6 % outside-face pixels
  CHECK(double(cv::countNonZero(mask == 0)) / 65536.0 == doctest::Approx(0.256).epsilon(0.05));
  cv::Mat v(256, 256, CV_16UC1, cv::Scalar(40000));
  apply_face_mask_u16(v, mask);
  CHECK(cv::countNonZero((v == 32768) != (mask == 0)) == 0);
  check_error([&] { load_face_mask("/nonexistent/mask.png", {256, 256}); }, "/nonexistent/mask.png", "face mask");
}

TEST_CASE("distance field edge cases (spec 9.5)") {
  const cv::Mat empty = cv::Mat::zeros(256, 256, CV_8UC1);
  CHECK(cv::countNonZero(truncated_distance(empty) != 1.0f) == 0);
  CHECK(cv::countNonZero(distance_field(empty) != 0.0f) == 0);
  cv::Mat one = empty.clone();
  one.at<uint8_t>(100, 50) = 255;
  const cv::Mat d = line_distance(one), t = truncated_distance(one), xs = distance_field(one);
  CHECK(d.at<float>(100, 50) == 0.0f);
  CHECK(d.at<float>(104, 53) == doctest::Approx(5.0 / 256).epsilon(1e-6));  // 3-4-5 triangle
  CHECK(d.at<float>(100, 60) == doctest::Approx(10.0 / 256).epsilon(1e-6));
  CHECK(t.at<float>(104, 53) == doctest::Approx(5.0 / 256 / 0.05).epsilon(1e-6));
  CHECK(t.at<float>(100, 63) == 1.0f);  // 13 px > 12.8 px truncation
  CHECK(t.at<float>(100, 62) < 1.0f);
  CHECK(xs.at<float>(100, 50) == doctest::Approx(-0.1f));
  CHECK(xs.at<float>(0, 255) == 0.0f);
  // other sizes: DF at the native size, then INTER_NEAREST to 256
  cv::Mat big = cv::Mat::zeros(512, 512, CV_8UC1);
  big.at<uint8_t>(200, 100) = 255;
  CHECK(truncated_distance(big).rows == 256);
}

TEST_CASE("golden preprocessing parity (prep/<i>)") {
  SEMM_REQUIRE_SHARED("golden prep fixtures");
  const std::string g = semm::test::shared_dir() + "/golden/small/prep/";
  const std::string data = semm::test::shared_dir() + "/data/facescape_sample/";
  const char* samples[3][2] = {{"212", "2_smile"}, {"340", "19_brow_raiser"}, {"527", "14_sadness"}};
  for (int i = 0; i < 3; ++i) {
    CAPTURE(i);
    const std::string dir = g + std::to_string(i) + "/";
    const auto png_line = load_f32(dir + "line/00_png.f32", 65536), png_disp = load_f32(dir + "disp/00_png.f32", 65536);
    // our readers give the fixture's pixels
    const cv::Mat lines = read_line_map(data + samples[i][0] + "/mask_simp_v6/" + samples[i][1] + ".png");
    const cv::Mat v = read_dpmap_png_u16(data + samples[i][0] + "/dpmap/" + samples[i][1] + ".png");
    int bad = 0;
    for (int k = 0; k < 65536; ++k)
      bad += float(lines.at<uint8_t>(k)) != png_line[size_t(k)] || float(v.at<uint16_t>(k)) != png_disp[size_t(k)];
    CHECK(bad == 0);
    CHECK(max_abs_diff(line_distance(lines), load_f32(dir + "line/04_ToDistanceMap.f32", 65536)) < 1e-6);
    CHECK(max_abs_diff(truncated_distance(lines), load_f32(dir + "line/05_ThresholdNormalize.f32", 65536)) < 1e-6);
    const cv::Mat xs = distance_field(lines);
    CHECK(max_abs_diff(xs, load_f32(dir + "line/08_Normalize.f32", 65536)) < 1e-6);
    const cv::Mat xd = read_dpmap_png(data + samples[i][0] + "/dpmap/" + samples[i][1] + ".png");
    CHECK(max_abs_diff(xd, load_f32(dir + "disp/04_Normalize.f32", 65536)) < 1e-6);
    const auto real = load_f32(dir + "real.f32", 2 * 65536);
    CHECK(max_abs_diff(xs, real, 0) < 1e-6);
    CHECK(max_abs_diff(xd, real, 65536) < 1e-6);
  }
}

namespace {
int run_cmd(int (*cmd)(int, char**), std::vector<std::string> args) {
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  return cmd(int(argv.size()), argv.data());
}
}  // namespace

TEST_CASE("commands: help, conversions, errors without partial output") {
  TempDir d;
  CHECK(run_cmd(cmd_convert, {"convert", "--help"}) == 0);
  CHECK(run_cmd(cmd_extract_lines, {"extract-lines", "--help"}) == 0);
  CHECK(run_cmd(cmd_distance_field, {"distance-field", "--help"}) == 0);
  CHECK(run_cmd(cmd_make_synthetic, {"make-synthetic", "--help"}) == 0);
  write_dpmap_png_u16(d / "a.png", all_uint16_values());
  CHECK(run_cmd(cmd_convert, {"convert", d / "a.png", d / "a.exr"}) == 0);
  CHECK(run_cmd(cmd_convert, {"convert", d / "a.exr", d / "b.png"}) == 0);
  CHECK(equal_u16(read_dpmap_png_u16(d / "b.png"), all_uint16_values()));
  CHECK(run_cmd(cmd_convert, {"convert", d / "missing.png", d / "out.exr"}) != 0);
  CHECK(run_cmd(cmd_convert, {"convert", d / "a.png"}) != 0);
  cv::imwrite(d / "u8.png", cv::Mat(256, 256, CV_8UC1, cv::Scalar(3)));
  CHECK(run_cmd(cmd_extract_lines, {"extract-lines", d / "u8.png", d / "lines.png"}) != 0);
  CHECK(run_cmd(cmd_extract_lines, {"extract-lines", d / "a.png", d / "lines.png", "--bogus"}) != 0);
  CHECK(!fs::exists(d / "out.exr"));
  CHECK(!fs::exists(d / "lines.png"));
  cv::Mat l = cv::Mat::zeros(256, 256, CV_8UC1);
  l.at<uint8_t>(30, 40) = 255;
  write_line_map(d / "l.png", l);
  CHECK(run_cmd(cmd_distance_field, {"distance-field", d / "l.png", d / "df.exr"}) == 0);
  CHECK(cv::norm(read_exr_channel(d / "df.exr"), truncated_distance(l), cv::NORM_INF) == 0.0);
  CHECK(run_cmd(cmd_distance_field, {"distance-field", d / "l.png", d / "df.png"}) == 0);
  const cv::Mat dfp = read_dpmap_png_u16(d / "df.png");
  CHECK(dfp.at<uint16_t>(30, 40) == 0);
  CHECK(dfp.at<uint16_t>(200, 200) == 65535);
  CHECK(run_cmd(cmd_distance_field, {"distance-field", d / "a.png", d / "df2.exr"}) != 0);  // 16-bit line map
  CHECK(!fs::exists(d / "df2.exr"));
  CHECK(run_cmd(cmd_make_synthetic, {"make-synthetic", d / "syn", "--ids", "1", "--seed", "3"}) == 0);
  CHECK(fs::exists(d / "syn/1/dpmap/20_brow_lower.png"));
  CHECK(fs::exists(d / "syn/info_list.txt"));
  CHECK(run_cmd(cmd_make_synthetic, {"make-synthetic", d / "syn", "--ids", "1"}) != 0);  // not empty
  CHECK(run_cmd(cmd_make_synthetic, {"make-synthetic", d / "syn2", "--ids", "zero"}) != 0);
  CHECK(!fs::exists(d / "syn2"));
  CHECK(run_cmd(cmd_extract_lines, {"extract-lines", d / "syn/1/dpmap/2_smile.png", d / "ex.png"}) == 0);
  const cv::Mat ex = read_line_map(d / "ex.png");
  CHECK(cv::countNonZero(ex) > 1000);
}
