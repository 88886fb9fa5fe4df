// Applying a displacement map to a UV-mapped triangle mesh (the original's
// detail_shape_process/utils.py:dpmap2verts): OBJ I/O, midpoint subdivision with interpolated
// UVs, area-weighted vertex normals, and displacement along the normals.
//
// Texture lookup: a UV (u, v) addresses the 256² map at row = H - v·H, column = u·W (FaceScape's
// convert_vt.obj addresses the map directly). We sample bilinearly there, with pixel centres at
// (column + 0.5, row + 0.5) and clamping at the border; a vertex on a UV seam (several texture
// coordinates) gets the mean of its samples, a vertex without UVs none. The vertex moves by
// x · 0.914 · scale (FaceScape mesh units) along its normal.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <string>

namespace semm::mesh {

struct Mesh {
  Eigen::MatrixX3d V;   // positions
  Eigen::MatrixX2d UV;  // texture coordinates (may be empty)
  Eigen::MatrixX3i F;   // triangles: position indices (0-based)
  Eigen::MatrixX3i FT;  // triangles: texture-coordinate indices (empty or same rows as F)
};

// Reads v / vt / f (v, v/vt, v/vt/vn, v//vn; negative indices; polygons fan-triangulated);
// other statements are ignored. Errors: "<path>:<line>: <problem>" (bad number, index out of
// range, face with < 3 corners, mixed corners with and without UVs), or "<path>: ..." for an
// unreadable file or a mesh without faces.
Mesh read_obj(const std::string& path);
// Writes v, vt and f (v/vt when UVs exist), atomically (temporary name + rename).
void write_obj(const std::string& path, const Mesh& m);

// `levels` rounds of midpoint subdivision: every triangle becomes 4; edge midpoints are shared
// between neighbours (positions keyed by position edges, UVs by texture edges).
Mesh subdivide_midpoint(const Mesh& m, int levels = 1);
// Area-weighted vertex normals (sum of un-normalised face normals), unit length; a vertex in no
// face gets (0, 0, 0).
Eigen::MatrixX3d vertex_normals(const Mesh& m);

// Bilinear map lookup at a UV (see above). map: CV_32FC1.
double sample_map(const cv::Mat& map, double u, double v);
// Per-vertex value of the map (mean over a vertex's texture coordinates; 0 without UVs).
Eigen::VectorXd sample_vertices(const Mesh& m, const cv::Mat& map);
// Moves every vertex by x · 0.914 · scale along its area-weighted normal.
Mesh displace(const Mesh& m, const cv::Mat& x_disp, double scale = 1.0);

}  // namespace semm::mesh
