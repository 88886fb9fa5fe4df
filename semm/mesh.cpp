#include "semm/mesh.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "preprocess/fs_util.h"

namespace semm::mesh {
namespace {

constexpr double kDispScale = 0.914;  // spec §9.4

[[noreturn]] void fail_at(const std::string& path, int line, const std::string& what) {
  throw std::runtime_error(path + ":" + std::to_string(line) + ": " + what);
}

double parse_number(const std::string& tok, const std::string& path, int line) {
  size_t used = 0;
  double v = 0;
  try {
    v = std::stod(tok, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != tok.size() || !std::isfinite(v)) fail_at(path, line, "bad number '" + tok + "'");
  return v;
}

// OBJ index (1-based, negative = from the end) -> 0-based, checked against the count so far.
int parse_index(const std::string& tok, long count, const char* what, const std::string& path, int line) {
  size_t used = 0;
  long i = 0;
  try {
    i = std::stol(tok, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != tok.size() || i == 0) fail_at(path, line, std::string("bad ") + what + " index '" + tok + "'");
  const long k = i > 0 ? i - 1 : count + i;
  if (k < 0 || k >= count)
    fail_at(path, line, std::string(what) + " index " + tok + " out of range (" + std::to_string(count) + " defined so far)");
  return int(k);
}

using Edge = std::pair<int, int>;
Edge edge(int a, int b) { return a < b ? Edge{a, b} : Edge{b, a}; }

}  // namespace

Mesh read_obj(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open mesh");
  std::vector<Eigen::Vector3d> V;
  std::vector<Eigen::Vector2d> UV;
  std::vector<Eigen::Vector3i> F, FT;
  bool any_uv_face = false, any_plain_face = false;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ss(line);
    std::string kw;
    if (!(ss >> kw) || kw[0] == '#') continue;
    std::vector<std::string> t;
    for (std::string s; ss >> s;) t.push_back(s);
    if (kw == "v") {
      if (t.size() < 3) fail_at(path, lineno, "vertex needs 3 coordinates");
      V.emplace_back(parse_number(t[0], path, lineno), parse_number(t[1], path, lineno), parse_number(t[2], path, lineno));
    } else if (kw == "vt") {
      if (t.size() < 2) fail_at(path, lineno, "texture coordinate needs 2 values");
      UV.emplace_back(parse_number(t[0], path, lineno), parse_number(t[1], path, lineno));
    } else if (kw == "f") {
      if (t.size() < 3) fail_at(path, lineno, "face needs at least 3 corners");
      std::vector<int> vi, ti;
      for (const auto& c : t) {
        const size_t s1 = c.find('/');
        vi.push_back(parse_index(c.substr(0, s1), long(V.size()), "vertex", path, lineno));
        if (s1 != std::string::npos) {
          const size_t s2 = c.find('/', s1 + 1);
          const std::string vt = c.substr(s1 + 1, s2 == std::string::npos ? std::string::npos : s2 - s1 - 1);
          if (!vt.empty()) ti.push_back(parse_index(vt, long(UV.size()), "texture coordinate", path, lineno));
        }
      }
      if (!ti.empty() && ti.size() != vi.size()) fail_at(path, lineno, "face mixes corners with and without texture coordinates");
      (ti.empty() ? any_plain_face : any_uv_face) = true;
      if (any_uv_face && any_plain_face) fail_at(path, lineno, "some faces have texture coordinates and some do not");
      for (size_t k = 1; k + 1 < vi.size(); ++k) {  // fan triangulation
        F.emplace_back(vi[0], vi[k], vi[k + 1]);
        if (!ti.empty()) FT.emplace_back(ti[0], ti[k], ti[k + 1]);
      }
    }
  }
  if (F.empty()) throw std::runtime_error(path + ": mesh has no faces");
  Mesh m;
  m.V.resize(long(V.size()), 3);
  for (size_t i = 0; i < V.size(); ++i) m.V.row(long(i)) = V[i];
  m.UV.resize(long(UV.size()), 2);
  for (size_t i = 0; i < UV.size(); ++i) m.UV.row(long(i)) = UV[i];
  m.F.resize(long(F.size()), 3);
  for (size_t i = 0; i < F.size(); ++i) m.F.row(long(i)) = F[i];
  m.FT.resize(long(FT.size()), 3);
  for (size_t i = 0; i < FT.size(); ++i) m.FT.row(long(i)) = FT[i];
  return m;
}

void write_obj(const std::string& path, const Mesh& m) {
  prep::write_atomically(path, [&](const std::string& tmp) {
    FILE* f = std::fopen(tmp.c_str(), "w");
    if (!f) return false;
    std::fprintf(f, "# %ld vertices, %ld faces (semm displace-mesh)\n", long(m.V.rows()), long(m.F.rows()));
    for (long i = 0; i < m.V.rows(); ++i) std::fprintf(f, "v %.9g %.9g %.9g\n", m.V(i, 0), m.V(i, 1), m.V(i, 2));
    for (long i = 0; i < m.UV.rows(); ++i) std::fprintf(f, "vt %.9g %.9g\n", m.UV(i, 0), m.UV(i, 1));
    const bool uv = m.FT.rows() == m.F.rows() && m.FT.rows() > 0;
    for (long i = 0; i < m.F.rows(); ++i) {
      if (uv)
        std::fprintf(f, "f %d/%d %d/%d %d/%d\n", m.F(i, 0) + 1, m.FT(i, 0) + 1, m.F(i, 1) + 1, m.FT(i, 1) + 1,
                     m.F(i, 2) + 1, m.FT(i, 2) + 1);
      else
        std::fprintf(f, "f %d %d %d\n", m.F(i, 0) + 1, m.F(i, 1) + 1, m.F(i, 2) + 1);
    }
    const bool ok = std::ferror(f) == 0;
    return std::fclose(f) == 0 && ok;
  });
}

Mesh subdivide_midpoint(const Mesh& m, int levels) {
  if (levels < 0) throw std::invalid_argument("subdivision levels must be >= 0");
  Mesh cur = m;
  const bool uv = m.FT.rows() == m.F.rows() && m.FT.rows() > 0;
  for (int l = 0; l < levels; ++l) {
    std::vector<Eigen::Vector3d> V(size_t(cur.V.rows()));
    for (long i = 0; i < cur.V.rows(); ++i) V[size_t(i)] = cur.V.row(i);
    std::vector<Eigen::Vector2d> UV(size_t(cur.UV.rows()));
    for (long i = 0; i < cur.UV.rows(); ++i) UV[size_t(i)] = cur.UV.row(i);
    std::map<Edge, int> vmid, tmid;
    auto mid_v = [&](int a, int b) {
      auto [it, added] = vmid.try_emplace(edge(a, b), int(V.size()));
      if (added) V.push_back(0.5 * (V[size_t(a)] + V[size_t(b)]));
      return it->second;
    };
    auto mid_t = [&](int a, int b) {
      auto [it, added] = tmid.try_emplace(edge(a, b), int(UV.size()));
      if (added) UV.push_back(0.5 * (UV[size_t(a)] + UV[size_t(b)]));
      return it->second;
    };
    Mesh next;
    next.F.resize(cur.F.rows() * 4, 3);
    if (uv) next.FT.resize(cur.F.rows() * 4, 3);
    for (long f = 0; f < cur.F.rows(); ++f) {
      const int a = cur.F(f, 0), b = cur.F(f, 1), c = cur.F(f, 2);
      const int ab = mid_v(a, b), bc = mid_v(b, c), ca = mid_v(c, a);
      next.F.row(4 * f + 0) << a, ab, ca;
      next.F.row(4 * f + 1) << ab, b, bc;
      next.F.row(4 * f + 2) << ca, bc, c;
      next.F.row(4 * f + 3) << ab, bc, ca;
      if (uv) {
        const int ta = cur.FT(f, 0), tb = cur.FT(f, 1), tc = cur.FT(f, 2);
        const int tab = mid_t(ta, tb), tbc = mid_t(tb, tc), tca = mid_t(tc, ta);
        next.FT.row(4 * f + 0) << ta, tab, tca;
        next.FT.row(4 * f + 1) << tab, tb, tbc;
        next.FT.row(4 * f + 2) << tca, tbc, tc;
        next.FT.row(4 * f + 3) << tab, tbc, tca;
      }
    }
    next.V.resize(long(V.size()), 3);
    for (size_t i = 0; i < V.size(); ++i) next.V.row(long(i)) = V[i];
    next.UV.resize(long(UV.size()), 2);
    for (size_t i = 0; i < UV.size(); ++i) next.UV.row(long(i)) = UV[i];
    cur = std::move(next);
  }
  return cur;
}

Eigen::MatrixX3d vertex_normals(const Mesh& m) {
  Eigen::MatrixX3d N = Eigen::MatrixX3d::Zero(m.V.rows(), 3);
  for (long f = 0; f < m.F.rows(); ++f) {
    const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
    const Eigen::Vector3d n = (b - a).cross(c - a);  // length = 2 * area: area weighting
    for (int k = 0; k < 3; ++k) N.row(m.F(f, k)) += n.transpose();
  }
  for (long i = 0; i < N.rows(); ++i) {
    const double len = N.row(i).norm();
    if (len > 0) N.row(i) /= len;
  }
  return N;
}

double sample_map(const cv::Mat& map, double u, double v) {
  if (map.type() != CV_32FC1 || map.empty()) throw std::invalid_argument("sample_map: expected a CV_32FC1 map");
  const int H = map.rows, W = map.cols;
  // continuous pixel coordinates of row = H - v H, col = u W, pixel centres at +0.5
  const double x = std::clamp(u * W - 0.5, 0.0, double(W - 1)), y = std::clamp(H - v * H - 0.5, 0.0, double(H - 1));
  const int x0 = std::min(int(x), W - 1), y0 = std::min(int(y), H - 1);
  const int x1 = std::min(x0 + 1, W - 1), y1 = std::min(y0 + 1, H - 1);
  const double fx = x - x0, fy = y - y0;
  const double top = (1 - fx) * map.at<float>(y0, x0) + fx * map.at<float>(y0, x1);
  const double bot = (1 - fx) * map.at<float>(y1, x0) + fx * map.at<float>(y1, x1);
  return (1 - fy) * top + fy * bot;
}

Eigen::VectorXd sample_vertices(const Mesh& m, const cv::Mat& map) {
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(m.V.rows()), cnt = Eigen::VectorXd::Zero(m.V.rows());
  if (m.FT.rows() != m.F.rows() || m.FT.rows() == 0) return sum;
  // one sample per distinct (vertex, texture coordinate) pair
  std::map<std::pair<int, int>, bool> seen;
  for (long f = 0; f < m.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int vi = m.F(f, k), ti = m.FT(f, k);
      if (!seen.emplace(std::make_pair(vi, ti), true).second) continue;
      sum[vi] += sample_map(map, m.UV(ti, 0), m.UV(ti, 1));
      cnt[vi] += 1;
    }
  for (long i = 0; i < sum.size(); ++i)
    if (cnt[i] > 0) sum[i] /= cnt[i];
  return sum;
}

Mesh displace(const Mesh& m, const cv::Mat& x_disp, double scale) {
  const Eigen::MatrixX3d N = vertex_normals(m);
  const Eigen::VectorXd d = sample_vertices(m, x_disp) * (kDispScale * scale);
  Mesh out = m;
  for (long i = 0; i < out.V.rows(); ++i) out.V.row(i) += d[i] * N.row(i);
  return out;
}

}  // namespace semm::mesh
