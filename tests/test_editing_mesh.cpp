// Meshes (OBJ I/O, subdivision, displacement along normals), renderings, sheets and animations.
#include <doctest/doctest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <fstream>

#include "semm/cli.h"
#include "semm/editing_output.h"
#include "semm/mesh.h"
#include "semm/render.h"
#include "test_editing_util.h"

using namespace semm;
namespace fs = std::filesystem;

namespace {
// UV sphere of radius r with a seam (duplicated texture coordinates along u = 0 / 1).
mesh::Mesh uv_sphere(double r, int nu, int nv) {
  mesh::Mesh m;
  std::vector<Eigen::Vector3d> V;
  std::vector<Eigen::Vector2d> T;
  std::vector<Eigen::Vector3i> F, FT;
  V.emplace_back(0, 0, r);  // north pole
  for (int j = 1; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      const double th = M_PI * j / nv, ph = 2 * M_PI * i / nu;
      V.emplace_back(r * std::sin(th) * std::cos(ph), r * std::sin(th) * std::sin(ph), r * std::cos(th));
    }
  V.emplace_back(0, 0, -r);
  for (int j = 0; j <= nv; ++j)
    for (int i = 0; i <= nu; ++i) T.emplace_back(double(i) / nu, 1.0 - double(j) / nv);
  auto vid = [&](int j, int i) { return j == 0 ? 0 : j == nv ? int(V.size()) - 1 : 1 + (j - 1) * nu + (i % nu); };
  auto tid = [&](int j, int i) { return j * (nu + 1) + i; };
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      if (j > 0) F.emplace_back(vid(j, i), vid(j + 1, i), vid(j, i + 1)), FT.emplace_back(tid(j, i), tid(j + 1, i), tid(j, i + 1));
      if (j < nv - 1)
        F.emplace_back(vid(j, i + 1), vid(j + 1, i), vid(j + 1, i + 1)), FT.emplace_back(tid(j, i + 1), tid(j + 1, i), tid(j + 1, i + 1));
    }
  auto fill3 = [](auto& M, const auto& rows) {
    M.resize(long(rows.size()), rows.empty() ? 3 : long(rows[0].size()));
    for (size_t k = 0; k < rows.size(); ++k) M.row(long(k)) = rows[k].transpose();
  };
  fill3(m.V, V);
  fill3(m.UV, T);
  fill3(m.F, F);
  fill3(m.FT, FT);
  return m;
}
}  // namespace

TEST_CASE("a constant displacement moves every sphere vertex by exactly that along its normal") {
  const std::string d = semm::test::edit_tmpdir("editing_mesh");
  mesh::Mesh s = uv_sphere(10.0, 24, 12);
  const cv::Mat x(256, 256, CV_32FC1, cv::Scalar(0.25));
  const double scale = 2.0, want = 0.25 * 0.914 * scale;
  mesh::Mesh out = mesh::displace(s, x, scale);
  const Eigen::MatrixX3d N = mesh::vertex_normals(s);
  for (long i = 0; i < s.V.rows(); ++i) {
    CHECK((out.V.row(i) - s.V.row(i) - want * N.row(i)).norm() < 1e-9);
    CHECK(std::fabs(out.V.row(i).norm() - (10.0 + want)) < 0.05);  // area-weighted normals are ~radial
  }
  // OBJ round trip, subdivision, and the CLI
  mesh::write_obj(d + "/sphere.obj", s);
  mesh::Mesh r = mesh::read_obj(d + "/sphere.obj");
  CHECK(r.V.rows() == s.V.rows());
  CHECK(r.F == s.F);
  CHECK((r.V - s.V).cwiseAbs().maxCoeff() < 1e-6);
  mesh::Mesh sub = mesh::subdivide_midpoint(s, 2);
  CHECK(sub.F.rows() == s.F.rows() * 16);
  const long E = s.F.rows() * 3 / 2;  // closed triangle mesh: edges = 3F/2
  CHECK(mesh::subdivide_midpoint(s, 1).V.rows() == s.V.rows() + E);
  prep::write_dpmap_png(d + "/const.png", x);
  REQUIRE(semm::test::call_cli(cli::cmd_displace_mesh, "displace-mesh",
                               {d + "/const.png", "--mesh", d + "/sphere.obj", "-o", d + "/out.obj", "--subdivide", "1", "--scale", "2"}) == 0);
  mesh::Mesh o = mesh::read_obj(d + "/out.obj");
  CHECK(o.F.rows() == s.F.rows() * 4);
}

TEST_CASE("a ramp on a plane gives the expected heights, with UVs interpolated by subdivision") {
  mesh::Mesh p;  // unit square in the xy plane, normal +z, uv = (x, y)
  p.V.resize(4, 3);
  p.V << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  p.UV = p.V.leftCols(2);
  p.F.resize(2, 3);
  p.F << 0, 1, 2, 0, 2, 3;
  p.FT = p.F;
  cv::Mat x(256, 256, CV_32FC1);
  for (int r = 0; r < 256; ++r)
    for (int c = 0; c < 256; ++c) x.at<float>(r, c) = float(c) / 255.f;  // ramp in u
  mesh::Mesh sub = mesh::subdivide_midpoint(p, 3);
  mesh::Mesh out = mesh::displace(sub, x, 1.0);
  for (long i = 0; i < sub.V.rows(); ++i) {
    const double u = sub.V(i, 0), col = std::clamp(u * 256 - 0.5, 0.0, 255.0);  // row = H - vH, col = uW
    CHECK(out.V(i, 2) == doctest::Approx(0.914 * col / 255.0).epsilon(1e-6));
    CHECK(sub.UV(i, 0) == doctest::Approx(u));
  }
}

TEST_CASE("bad OBJ input names the file and line") {
  const std::string d = semm::test::edit_tmpdir("editing_mesh_bad");
  auto error_of = [&](const std::string& text) {
    std::ofstream(d + "/bad.obj") << text;
    try {
      mesh::read_obj(d + "/bad.obj");
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CHECK(error_of("v 0 0 0\nv 1 0 x\n") == d + "/bad.obj:2: bad number 'x'");
  CHECK(error_of("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n") == d + "/bad.obj:4: vertex index 4 out of range (3 defined so far)");
  CHECK(error_of("v 0 0 0\nv 1 0 0\nf 1 2\n") == d + "/bad.obj:3: face needs at least 3 corners");
  CHECK(error_of("v 0 0 0\n") == d + "/bad.obj: mesh has no faces");
  CHECK(semm::test::call_cli(cli::cmd_displace_mesh, "displace-mesh", {"x.png", "--mesh", d + "/bad.obj", "-o", d + "/o.obj"}) != 0);
  CHECK(!fs::exists(d + "/o.obj"));
}

TEST_CASE("renderings: shading follows the gradient, normal maps, sheets, animations") {
  const std::string d = semm::test::edit_tmpdir("editing_render");
  cv::Mat flat = cv::Mat::zeros(64, 64, CV_32FC1), bump = flat.clone();
  cv::circle(bump, {32, 32}, 10, 0.5, -1);
  cv::GaussianBlur(bump, bump, {0, 0}, 3);
  render::RenderOptions ro;
  cv::Mat a = render::render_shaded(flat, ro), b = render::render_shaded(bump, ro);
  CHECK(a.type() == CV_8UC3);
  CHECK(cv::norm(a.row(5), a.row(50), cv::NORM_INF) == 0);  // flat = uniform
  // the key light comes from the upper left: the bump's upper-left flank is brighter than its lower-right
  CHECK(cv::mean(b(cv::Rect(20, 20, 6, 6)))[0] > cv::mean(b(cv::Rect(38, 38, 6, 6)))[0] + 5);
  cv::Mat n = render::render_normals(flat, ro);
  CHECK(n.at<cv::Vec3b>(10, 10) == cv::Vec3b(255, 128, 128));  // (0, 0, 1) -> B 255, G/R mid
  ro.upscale = 2;
  CHECK(render::render_shaded(bump, ro).size() == cv::Size(128, 128));
  cv::Mat sheet = render::make_sheet({a, b, bump}, {"flat", "bump", "raw"}, 2);
  CHECK(sheet.cols > 2 * 64);
  CHECK(sheet.rows > 2 * 64);
  std::vector<cv::Mat> frames;
  for (int i = 0; i < 4; ++i) frames.push_back(render::render_shaded(bump * (i / 3.0), {}));
  edit::write_animation(d + "/a.gif", frames, 15);
  edit::write_animation(d + "/a.avi", frames, 15);
  const std::string g = semm::test::file_bytes(d + "/a.gif");
  CHECK(g.substr(0, 6) == "GIF89a");
  CHECK(g.back() == ';');
  CHECK(fs::file_size(d + "/a.avi") > 0);
  edit::write_animation(d + "/b.gif", frames, 15);
  CHECK(semm::test::file_bytes(d + "/b.gif") == g);  // deterministic palette
  try {  // mp4v: whichever way this OpenCV build goes, no file is left half-written
    edit::write_animation(d + "/a.mp4", frames, 15);
    MESSAGE("mp4v in .mp4: available");
  } catch (const std::exception& e) {
    MESSAGE("mp4v in .mp4: ", e.what());
    CHECK(!fs::exists(d + "/a.mp4"));
  }
  // the render command
  prep::write_dpmap_png(d + "/m.png", cv::Mat::zeros(256, 256, CV_32FC1));
  CHECK(semm::test::call_cli(cli::cmd_render, "render", {d + "/m.png", "-o", d + "/r.png", "--normals"}) == 0);
  CHECK(cv::imread(d + "/r.png").size() == cv::Size(256, 256));
}
