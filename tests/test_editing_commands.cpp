// Every editing command on a synthetic map with random small-config weights (runs anywhere):
// the files each writes, composition, and every error case (one clear line, non-zero exit, no
// partial output).
#include <doctest/doctest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <fstream>

#include "preprocess/map_io.h"
#include "semm/cli.h"
#include "semm/editing.h"
#include "semm/editing_job.h"
#include "semm/editing_output.h"
#include "semm/expressions.h"
#include "test_editing_util.h"

using namespace semm;
using semm::test::call_cli;
using semm::test::list_dir;
namespace fs = std::filesystem;

namespace {
struct Setup {
  std::string dir, ckpt, map;
};
Setup setup(const std::string& name) {
  Setup s;
  s.dir = semm::test::edit_tmpdir(name);
  std::tie(s.ckpt, s.map) = semm::test::random_checkpoint_and_map(s.dir);
  return s;
}
std::vector<std::string> base(const Setup& s) { return {s.map, "--checkpoint", s.ckpt, "--mask", "none"}; }
std::vector<std::string> operator+(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}
bool exists(const std::string& p) { return fs::exists(p); }
}  // namespace

TEST_CASE("reconstruct, edit-expression, edit-age and edit-lines write their files") {
  Setup s = setup("editing_single");
  const std::string d = s.dir;
  REQUIRE(call_cli(cli::cmd_reconstruct, "reconstruct", base(s) + std::vector<std::string>{"-o", d + "/rec.png", "--render", "--sheet"}) == 0);
  CHECK(exists(d + "/rec.png"));
  CHECK(exists(d + "/rec_lines.png"));
  CHECK(exists(d + "/rec_render.png"));
  CHECK(exists(d + "/rec_sheet.png"));
  CHECK(prep::read_dpmap_png_u16(d + "/rec.png").size() == cv::Size(256, 256));
  CHECK(cv::imread(d + "/rec_render.png").type() == CV_8UC3);

  // expression + age compose on one latent; the output differs from either edit alone
  REQUIRE(call_cli(cli::cmd_edit_expression, "edit-expression", base(s) + std::vector<std::string>{"--to", "2_smile", "-o", d + "/smile.exr"}) == 0);
  REQUIRE(call_cli(cli::cmd_edit_age, "edit-age", base(s) + std::vector<std::string>{"--age", "60", "--to", "2_smile", "-o", d + "/smile60.exr"}) == 0);
  REQUIRE(call_cli(cli::cmd_edit_age, "edit-age", base(s) + std::vector<std::string>{"--age", "60", "-o", d + "/age60.exr"}) == 0);
  cv::Mat a = edit::read_exr(d + "/smile.exr", "Y"), b = edit::read_exr(d + "/smile60.exr", "Y"), c = edit::read_exr(d + "/age60.exr", "Y");
  CHECK(cv::norm(a, b, cv::NORM_INF) > 0);
  CHECK(cv::norm(b, c, cv::NORM_INF) > 0);
  cv::Mat df = edit::read_exr(d + "/smile.exr", "DF");
  double lo, hi;
  cv::minMaxLoc(df, &lo, &hi);
  CHECK(lo >= -0.1 - 1e-6);
  CHECK(hi <= 1e-6);

  // 51 FaceScape weights from a file = the key expression's row
  {
    std::ofstream w(d + "/w51.txt");
    auto row = expression_weights51(1);
    for (float x : row) w << x << " ";
  }
  REQUIRE(call_cli(cli::cmd_edit_expression, "edit-expression", base(s) + std::vector<std::string>{"--weights", d + "/w51.txt", "-o", d + "/w.exr"}) == 0);
  CHECK(semm::test::file_bytes(d + "/w.exr") == semm::test::file_bytes(d + "/smile.exr"));

  // edit-lines: strokes are added to / removed from the extracted line map
  edit::InputOptions in;
  in.mask = "none";
  cv::Mat lines0 = edit::prepare_input(s.map, in).lines;
  cv::Mat draw = cv::Mat::zeros(256, 256, CV_8UC1), erase = cv::Mat::zeros(256, 256, CV_8UC1);
  cv::line(draw, {40, 200}, {200, 200}, 255, 2);
  erase(cv::Rect(0, 0, 256, 100)).setTo(255);
  cv::imwrite(d + "/draw.png", draw);
  cv::imwrite(d + "/erase.png", erase);
  REQUIRE(call_cli(cli::cmd_edit_lines, "edit-lines",
                   base(s) + std::vector<std::string>{"--draw", d + "/draw.png", "--erase", d + "/erase.png", "-o", d + "/el.png", "--sheet"}) == 0);
  cv::Mat el = prep::read_line_map(d + "/el_lines.png");
  CHECK(cv::countNonZero(el(cv::Rect(0, 0, 256, 100))) == 0);
  CHECK(cv::countNonZero(el & draw) == cv::countNonZero(draw(cv::Rect(0, 100, 256, 156))));
  cv::Mat keep = lines0.clone();
  keep(cv::Rect(0, 0, 256, 100)).setTo(0);
  CHECK(cv::countNonZero(keep & ~el) == 0);
  CHECK(exists(d + "/el_sheet.png"));
  CHECK(semm::test::file_bytes(d + "/el.png") != semm::test::file_bytes(d + "/rec.png"));
  // no temporaries are left behind anywhere
  for (const auto& f : list_dir(d)) CHECK_MESSAGE(f.find(".partial") == std::string::npos, f);
}

TEST_CASE("sequences: --all, interpolate, animate and age-progression write numbered frames and an animation") {
  Setup s = setup("editing_seq");
  const std::string d = s.dir;
  REQUIRE(call_cli(cli::cmd_edit_expression, "edit-expression", base(s) + std::vector<std::string>{"--all", "-o", d + "/all", "--video", "none"}) == 0);
  CHECK(list_dir(d + "/all").size() == 20);
  CHECK(exists(d + "/all/20_brow_lower.png"));

  REQUIRE(call_cli(cli::cmd_interpolate, "interpolate",
                   base(s) + std::vector<std::string>{"--to", "19_brow_raiser", "--frames", "3", "-o", d + "/int", "--format", "both", "--sheet"}) == 0);
  CHECK(list_dir(d + "/int") == std::vector<std::string>{"frame_000.exr", "frame_000.png", "frame_001.exr", "frame_001.png",
                                                         "frame_002.exr", "frame_002.png", "sequence.gif", "sheet.png"});
  // frame 0 of the interpolation is the reconstruction
  REQUIRE(call_cli(cli::cmd_reconstruct, "reconstruct", base(s) + std::vector<std::string>{"-o", d + "/rec.exr"}) == 0);
  CHECK(cv::norm(edit::read_exr(d + "/rec.exr", "Y"), edit::read_exr(d + "/int/frame_000.exr", "Y"), cv::NORM_INF) == 0);
  cv::Mat gif = cv::imread(d + "/int/sequence.gif");  // OpenCV 4.6 cannot read GIFs: just check the header
  (void)gif;
  CHECK(semm::test::file_bytes(d + "/int/sequence.gif").substr(0, 6) == "GIF89a");

  // a clip in FaceScape's format: 4 frames, --max-frames keeps 3
  {
    std::ofstream c(d + "/clip.txt");
    for (int f = 0; f < 4; ++f) {
      c << "FS 5 I " << f << " 1 P 0 0 0 1 0 0 0 C 51";
      for (int i = 0; i < 51; ++i) c << " " << (i == 30 || i == 31 ? 0.2f * f : 0.f);
      c << " E 1 2 3 4 M 0\n";
    }
  }
  REQUIRE(call_cli(cli::cmd_animate, "animate",
                   base(s) + std::vector<std::string>{"--clip", d + "/clip.txt", "--max-frames", "3", "-o", d + "/anim", "--video", d + "/anim.avi"}) == 0);
  CHECK(list_dir(d + "/anim") == std::vector<std::string>{"frame_000.png", "frame_001.png", "frame_002.png"});
  CHECK(fs::file_size(d + "/anim.avi") > 0);
  auto clip = edit::read_clip(d + "/clip.txt");
  REQUIRE(clip.frames.size() == 4);
  CHECK(clip.frames[1][30] == doctest::Approx(0.2f * 0.8f));  // use_fs_pro
  CHECK(edit::read_clip(d + "/clip.txt", false).frames[1][30] == doctest::Approx(0.2f));

  REQUIRE(call_cli(cli::cmd_age_progression, "age-progression",
                   base(s) + std::vector<std::string>{"--frames", "2", "--to", "2_smile", "-o", d + "/age", "--render"}) == 0);
  CHECK(list_dir(d + "/age") == std::vector<std::string>{"frame_000.png", "frame_000_render.png", "frame_001.png",
                                                         "frame_001_render.png", "sequence.gif"});
}

TEST_CASE("errors: one clear line, non-zero exit, no output files") {
  Setup s = setup("editing_errors");
  const std::string d = s.dir, out = d + "/out";
  fs::create_directories(out);
  cv::Mat m8(256, 256, CV_8UC1, cv::Scalar(128));
  cv::imwrite(d + "/eight_bit.png", m8);
  prep::write_dpmap_png(d + "/wide.png", cv::Mat::zeros(256, 300, CV_32FC1));
  cv::imwrite(d + "/small_mask.png", cv::Mat::zeros(128, 128, CV_8UC1));
  auto job = [&](edit::Command c) {
    edit::Job j;
    j.command = c;
    j.input = s.map;
    j.in.mask = "none";
    j.model.checkpoint = s.ckpt;
    j.output = out + "/x.png";
    return j;
  };
  auto error_of = [](const std::function<void()>& f) {
    try {
      f();
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  edit::Job j = job(edit::Command::Reconstruct);
  j.model.checkpoint = d + "/missing.safetensors";
  CHECK(error_of([&] { edit::run_job(j); }) == d + "/missing.safetensors: checkpoint not found");
  j = job(edit::Command::Reconstruct);
  j.input = d + "/eight_bit.png";
  CHECK(error_of([&] { edit::run_job(j); }).find(d + "/eight_bit.png") == 0);
  j.input = d + "/wide.png";
  CHECK(error_of([&] { edit::run_job(j); }).find(d + "/wide.png") == 0);
  j = job(edit::Command::EditExpression);
  j.edit.expression = "2_smirk";
  CHECK(error_of([&] { edit::run_job(j); }).find("unknown expression '2_smirk'") != std::string::npos);
  j = job(edit::Command::EditAge);
  j.edit.age_years = 80;
  CHECK(error_of([&] { edit::run_job(j); }).find("outside the trained range 16..68") != std::string::npos);
  j = job(edit::Command::EditLines);
  j.draw = d + "/small_mask.png";
  CHECK(error_of([&] { edit::run_job(j); }) == d + "/small_mask.png: stroke mask is 128x128, the line map is 256x256");
  j = job(edit::Command::Animate);
  {
    std::ofstream c(d + "/bad_clip.txt");
    c << "FS 5 C 51 0.1 0.2\n";
  }
  j.clip = d + "/bad_clip.txt";
  j.output = out + "/anim";
  CHECK(error_of([&] { edit::run_job(j); }) == d + "/bad_clip.txt:1: expected 51 weights after 'C 51'");
  CHECK(!exists(out + "/anim"));  // the folder it created is removed again

  // the same through the CLI: non-zero exit, nothing written
  const std::vector<std::vector<std::string>> bad = {
      {s.map, "-o", out + "/a.png", "--to", "2_smile"},                                          // no checkpoint
      {d + "/eight_bit.png", "--checkpoint", s.ckpt, "-o", out + "/a.png", "--to", "2_smile"},  // depth
      {d + "/wide.png", "--checkpoint", s.ckpt, "-o", out + "/a.png", "--to", "2_smile"},       // size
      {s.map, "--checkpoint", s.ckpt, "-o", out + "/a.png", "--to", "2_smirk"},                 // name
      {s.map, "--checkpoint", s.ckpt, "-o", out + "/a.png", "--to", "2_smile", "--age", "12"},  // age
      {s.map, "--checkpoint", s.ckpt, "-o", out + "/a.png", "--bogus"},                         // option
  };
  for (const auto& args : bad) CHECK(call_cli(cli::cmd_edit_expression, "edit-expression", args) != 0);
  CHECK(call_cli(cli::cmd_edit_lines, "edit-lines", base(s) + std::vector<std::string>{"--draw", d + "/small_mask.png", "-o", out + "/l.png"}) != 0);
  CHECK(list_dir(out).empty());
  CHECK(call_cli(cli::cmd_edit_expression, "edit-expression", {"--help"}) == 0);

  // the real binary: exactly one line on stderr
  const std::string exe = std::string(SEMM_BINARY_DIR) + "/examples/semm";
  if (fs::exists(exe)) {
    const std::string err = d + "/stderr.txt";
    const int rc = std::system((exe + " edit-age " + s.map + " --checkpoint " + s.ckpt + " -o " + out + "/b.png --age 99 2> " + err).c_str());
    CHECK(rc != 0);
    const std::string text = semm::test::file_bytes(err);
    CHECK(std::count(text.begin(), text.end(), '\n') == 1);
    CHECK(text.find("semm edit-age: --age 99 is outside the trained range 16..68 years") == 0);
    CHECK(list_dir(out).empty());
  }
}
