// Editing commands against the original (golden small weights + fixed noise, the fixture's own
// source files as input), library call == CLI, determinism.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>

#include "host/autograd.h"
#include "preprocess/distance_field.h"
#include "semm/cli.h"
#include "semm/editing.h"
#include "semm/editing_job.h"
#include "semm/editing_output.h"
#include "semm/fixture.h"
#include "test_editing_util.h"
#include "test_util.h"

using namespace semm;
using semm::test::call_cli;

namespace {

struct Golden {
  std::string dir, ckpt, noise, disp, lines;
};

// Checkpoint + noise file from the golden small fixture, and sample 0's source files.
Golden golden_setup() {
  Golden g;
  const std::string shared = semm::test::shared_dir();
  g.dir = semm::test::edit_tmpdir("editing_golden");
  Model m = Model::from_fixture(shared + "/golden/small", SemmConfig::small());
  g.ckpt = g.dir + "/small.safetensors";
  g.noise = g.dir + "/noise.safetensors";
  m.save(g.ckpt);
  m.save_noise(g.noise);
  // manifest.json -> batch[0]: 212/1_neutral, no flip
  g.disp = shared + "/data/facescape_sample/212/dpmap/1_neutral.png";
  g.lines = shared + "/data/facescape_sample/212/mask_simp_v6/1_neutral.png";
  return g;
}

// max |a - b| over a plane, and the parity bound of the project.
double max_diff(const cv::Mat& a, const float* b) {
  double e = 0;
  for (int r = 0; r < a.rows; ++r)
    for (int c = 0; c < a.cols; ++c) e = std::max(e, double(std::fabs(a.at<float>(r, c) - b[r * a.cols + c])));
  return e;
}
double max_abs(const float* b, size_t n) {
  double m = 0;
  for (size_t i = 0; i < n; ++i) m = std::max(m, double(std::fabs(b[i])));
  return m;
}

}  // namespace

TEST_CASE("the input pipeline with --lines and no mask reproduces the fixture batch") {
  SEMM_REQUIRE_SHARED("editing input pipeline parity");
  Golden g = golden_setup();
  Fixture fx(semm::test::shared_dir() + "/golden/small");
  edit::InputOptions opt;
  opt.lines = g.lines;  // mask "auto": none with --lines
  CHECK(edit::resolve_face_mask(opt).empty());
  edit::PreparedInput in = edit::prepare_input(g.disp, opt);
  auto real = fx.host("batch/real");
  const size_t plane = 256 * 256;
  const double e_df = max_diff(in.df, real.data()), e_d = max_diff(in.disp, real.data() + plane);
  MESSAGE("input pipeline vs batch/real[0]: distance field ", e_df, ", displacement ", e_d);
  CHECK(e_df <= 1e-6);
  CHECK(e_d == 0.0);
}

TEST_CASE("CLI expression and age edits equal the original's (EXR, golden small)") {
  SEMM_REQUIRE_SHARED("editing CLI parity");
  Golden g = golden_setup();
  Fixture fx(semm::test::shared_dir() + "/golden/small");
  const size_t plane = 256 * 256;
  auto check = [&](const std::string& file, const std::vector<float>& golden, int i, const std::string& what) {
    const float* gd = golden.data() + (size_t(i) * 2 + 1) * plane;
    const float* gs = golden.data() + (size_t(i) * 2 + 0) * plane;
    cv::Mat y = edit::read_exr(file, "Y"), df = edit::read_exr(file, "DF");
    cv::Mat x;
    y.convertTo(x, CV_32F, 1.0 / 0.914);
    const double ed = max_diff(x, gd), es = max_diff(df, gs);
    const double bd = 1e-4 * max_abs(gd, plane) + 1e-5, bs = 1e-4 * max_abs(gs, plane) + 1e-5;
    MESSAGE(what, ": displacement max err ", ed, " (bound ", bd, "), distance ", es, " (bound ", bs, ")");
    CHECK_MESSAGE(ed <= bd, what);
    CHECK_MESSAGE(es <= bs, what);
  };
  const auto exp_out = fx.host("forward/exp_edit/out"), age_out = fx.host("forward/age_edit/out");
  const char* names[3] = {"2_smile", "19_brow_raiser", "5_jaw_left"};
  for (int i = 0; i < 3; ++i) {
    const std::string out = g.dir + "/" + names[i] + ".exr";
    REQUIRE(call_cli(cli::cmd_edit_expression, "edit-expression",
                     {g.disp, "--lines", g.lines, "--checkpoint", g.ckpt, "--noise", g.noise, "--to", names[i], "-o", out}) == 0);
    check(out, exp_out, i, names[i]);
  }
  const char* ages[3] = {"16", "42", "68"};
  for (int i = 0; i < 3; ++i) {
    const std::string out = g.dir + "/age_" + ages[i] + ".exr";
    REQUIRE(call_cli(cli::cmd_edit_age, "edit-age",
                     {g.disp, "--lines", g.lines, "--checkpoint", g.ckpt, "--noise", g.noise, "--age", ages[i], "-o", out}) == 0);
    check(out, age_out, i, std::string("age ") + ages[i]);
  }
  // the library call writes the same bytes as the command line
  edit::Job j;
  j.command = edit::Command::EditExpression;
  j.input = g.disp;
  j.in.lines = g.lines;
  j.model.checkpoint = g.ckpt;
  j.model.noise = g.noise;
  j.edit.expression = "2_smile";
  j.output = g.dir + "/lib_2_smile.exr";
  edit::run_job(j);
  CHECK(semm::test::file_bytes(j.output) == semm::test::file_bytes(g.dir + "/2_smile.exr"));
  // composed edit: --to 2_smile --age 60 == T_age(T_exp(z)) by the library
  const std::string comp = g.dir + "/smile60.exr";
  REQUIRE(call_cli(cli::cmd_edit_expression, "edit-expression",
                   {g.disp, "--lines", g.lines, "--checkpoint", g.ckpt, "--noise", g.noise, "--to", "2_smile", "--age",
                    "60", "-o", comp}) == 0);
  {
    NoGrad ng;
    Model m = edit::load_model(j.model);
    edit::InputOptions in;
    in.lines = g.lines;
    Latent z = edit::encode(m, {edit::prepare_input(g.disp, in)});
    auto d = edit::decode(m, m.transform_age(m.transform_expression(z, "2_smile"), 60.f, AgeUnit::Years));
    cv::Mat y = edit::read_exr(comp, "Y"), want;
    d[0].disp.convertTo(want, CV_32F, 0.914);
    CHECK(cv::norm(y, want, cv::NORM_INF) == 0.0);
  }
}

TEST_CASE("the same edit twice is bit-identical, and the noise seed matters") {
  const std::string dir = semm::test::edit_tmpdir("editing_determinism");
  auto [ckpt, map] = semm::test::random_checkpoint_and_map(dir);
  auto run = [&](const std::string& out, const std::string& seed) {
    return call_cli(cli::cmd_edit_expression, "edit-expression",
                    {map, "--checkpoint", ckpt, "--mask", "none", "--to", "16_grin", "--noise-seed", seed, "-o", out});
  };
  REQUIRE(run(dir + "/a.png", "0") == 0);
  REQUIRE(run(dir + "/b.png", "0") == 0);
  REQUIRE(run(dir + "/c.png", "5") == 0);
  const std::string a = semm::test::file_bytes(dir + "/a.png");
  CHECK(!a.empty());
  CHECK(a == semm::test::file_bytes(dir + "/b.png"));
  CHECK(a != semm::test::file_bytes(dir + "/c.png"));
}
