// Pictures of displacement maps: a shaded rendering (normals from the displacement gradient,
// Lambert with a key and a fill light, optional albedo), the normal-map rendering of the paper's
// user study, line overlays, and labelled comparison sheets. Used by the CLI (--render, --sheet),
// the training sample sheets and the interactive editor.
#pragma once

#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace semm::render {

struct RenderOptions {
  // Height = x * 0.914 (FaceScape mesh units) * strength. 4 = the Blender Displacement node
  // scale of the original's renders (spec §11.11); raise it to exaggerate fine wrinkles.
  float strength = 4.0f;
  // Mesh units per map pixel: the 256² UV map spans roughly 200 units of face width.
  float pixel_size = 0.8f;
  // Light directions in image space (x right, y down, z toward the viewer); normalised on use.
  cv::Vec3f key_dir{-0.45f, -0.55f, 1.0f}, fill_dir{0.8f, 0.25f, 0.6f};
  float key = 0.85f, fill = 0.30f, ambient = 0.12f;
  cv::Vec3f albedo{0.62f, 0.72f, 0.86f};  // BGR skin tone, used when albedo_map is empty
  cv::Mat albedo_map;                     // optional 8-bit BGR (or gray) base colour, any size
  int upscale = 1;                        // output side = map side * upscale (bicubic height)
};

// Unit normals (CV_32FC3, x right, y down, z toward the viewer) of the height field
// x * 0.914 * strength with central differences (one-sided at the border).
cv::Mat displacement_normals(const cv::Mat& x_disp, float strength = 4.0f, float pixel_size = 0.8f);
// Shaded 8-bit BGR picture of a displacement map x (CV_32FC1, the network's [-1, 1) units).
cv::Mat render_shaded(const cv::Mat& x_disp, const RenderOptions& opt = {});
// Normal-map picture (the paper's user study): BGR = 255 (n + 1) / 2 with R = x (right),
// G = y (up, OpenGL convention), B = z.
cv::Mat render_normals(const cv::Mat& x_disp, const RenderOptions& opt = {});
// The original's visualisation of a map: uint8((x + 1) / 2 * 255), clipped; gray.
cv::Mat displacement_to_u8(const cv::Mat& x_disp);
// Draws a 0/255 line map over an 8-bit BGR picture (resized to it) in `color` with `alpha`.
cv::Mat overlay_lines(const cv::Mat& bgr, const cv::Mat& lines, const cv::Scalar& color = {40, 40, 230},
                      double alpha = 0.6);

// Any picture as 8-bit BGR: CV_8UC1/3/4 as is, CV_32FC1 / CV_64FC1 as a displacement map
// (displacement_to_u8).
cv::Mat to_bgr8(const cv::Mat& img);
// Tiles images (to_bgr8, each scaled to the first one's height) into `cols` columns, with each
// label written in a strip above its tile. Missing labels are blank. Throws on no images.
cv::Mat make_sheet(const std::vector<cv::Mat>& images, const std::vector<std::string>& labels, int cols);

}  // namespace semm::render
