// `semm render` and `semm displace-mesh`: pictures and meshes of a displacement map (no network).
#include <opencv2/imgcodecs.hpp>

#include <cstdio>
#include <stdexcept>
#include <string>

#include "preprocess/fs_util.h"
#include "preprocess/map_io.h"
#include "semm/cli.h"
#include "semm/editing.h"
#include "semm/cli_args.h"
#include "semm/mesh.h"
#include "semm/render.h"

namespace semm::cli {
namespace {

const char* kRenderUsage =
    "semm render MAP -o OUT.png [--normals] [--strength S] [--upscale N] [--albedo IMG] [--lines LINEMAP]\n"
    "  shaded picture of a displacement map (16-bit PNG or EXR): normals from the gradient of x*0.914*S,\n"
    "  Lambert with a key and a fill light\n"
    "  --normals      the normal-map picture of the paper's user study instead (R = x, G = y up, B = z)\n"
    "  --strength S   displacement exaggeration (default 4, the original's Blender displacement scale)\n"
    "  --upscale N    output side = 256*N (bicubic height), default 1\n"
    "  --albedo IMG   base colour image (any size; default a flat skin tone)\n"
    "  --lines FILE   draw this 0/255 line map over the picture";

const char* kMeshUsage =
    "semm displace-mesh MAP --mesh IN.obj -o OUT.obj [--subdivide N] [--scale S]\n"
    "  moves every vertex of a UV-mapped OBJ by x*0.914*S along its area-weighted normal, x read at\n"
    "  row = H - v*H, column = u*W (bilinear; convert_vt.obj addresses the 256x256 map directly)\n"
    "  --subdivide N  N rounds of midpoint subdivision first (UVs interpolated), default 0\n"
    "  --scale S      displacement scale, default 1";

}  // namespace

int cmd_render(int argc, char** argv) {
  if (wants_help(argc, argv)) return std::printf("usage: %s\n", kRenderUsage), 0;
  try {
    std::string in, out, albedo, lines;
    bool normals = false;
    render::RenderOptions ro;
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= argc) throw std::invalid_argument("missing value after " + a);
        return argv[++i];
      };
      if (a == "-o") out = value();
      else if (a == "--normals") normals = true;
      else if (a == "--strength") ro.strength = float(parse_double(a, value()));
      else if (a == "--upscale") ro.upscale = int(parse_double(a, value()));
      else if (a == "--albedo") albedo = value();
      else if (a == "--lines") lines = value();
      else if (a.rfind("-", 0) == 0) throw std::invalid_argument("unknown option " + a + " (see semm render --help)");
      else if (in.empty()) in = a;
      else throw std::invalid_argument("unexpected argument '" + a + "'");
    }
    if (in.empty() || out.empty()) throw std::invalid_argument("expected a map and -o OUT.png");
    if (prep::file_extension(out) != ".png" && prep::file_extension(out) != ".jpg")
      throw std::runtime_error(out + ": renders are written as .png or .jpg");
    if (ro.upscale < 1 || ro.upscale > 16) throw std::invalid_argument("--upscale must be 1..16");
    const cv::Mat x = edit::read_input_map(in);
    if (!albedo.empty()) {
      prep::require_file(albedo);
      ro.albedo_map = cv::imread(albedo, cv::IMREAD_COLOR);
      if (ro.albedo_map.empty()) throw std::runtime_error(albedo + ": cannot decode albedo image");
    }
    cv::Mat pic = normals ? render::render_normals(x, ro) : render::render_shaded(x, ro);
    if (!lines.empty()) pic = render::overlay_lines(pic, prep::read_line_map(lines));
    prep::write_atomically(out, [&](const std::string& tmp) { return cv::imwrite(tmp, pic); });
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "semm render: %s\n", e.what());
    return 1;
  }
}

int cmd_displace_mesh(int argc, char** argv) {
  if (wants_help(argc, argv)) return std::printf("usage: %s\n", kMeshUsage), 0;
  try {
    std::string in, out, mesh_path;
    int levels = 0;
    double scale = 1.0;
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= argc) throw std::invalid_argument("missing value after " + a);
        return argv[++i];
      };
      if (a == "-o") out = value();
      else if (a == "--mesh") mesh_path = value();
      else if (a == "--subdivide") {
        const double v = parse_double(a, value());
        if (v < 0 || v > 6 || v != int(v)) throw std::invalid_argument("--subdivide expects an integer 0..6");
        levels = int(v);
      } else if (a == "--scale") scale = parse_double(a, value());
      else if (a.rfind("-", 0) == 0) throw std::invalid_argument("unknown option " + a + " (see semm displace-mesh --help)");
      else if (in.empty()) in = a;
      else throw std::invalid_argument("unexpected argument '" + a + "'");
    }
    if (in.empty() || mesh_path.empty() || out.empty()) throw std::invalid_argument("expected a map, --mesh IN.obj and -o OUT.obj");
    if (prep::file_extension(out) != ".obj") throw std::runtime_error(out + ": output must be an .obj file");
    const cv::Mat x = edit::read_input_map(in);
    mesh::Mesh m = mesh::read_obj(mesh_path);
    if (m.FT.rows() == 0) throw std::runtime_error(mesh_path + ": mesh has no texture coordinates to address the map");
    mesh::write_obj(out, mesh::displace(mesh::subdivide_midpoint(m, levels), x, scale));
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "semm displace-mesh: %s\n", e.what());
    return 1;
  }
}

}  // namespace semm::cli
