// Output files of the editing commands: an all-or-nothing set of files (temporary names in the
// destination folder, renamed at the end), map files by extension, and animations (GIF by our
// own encoder; AVI/MJPG and MP4 through OpenCV's VideoWriter).
#pragma once

#include <opencv2/core.hpp>

#include <string>
#include <vector>

#include "preprocess/map_io.h"

namespace semm::edit {

// Every output goes through stage(final) -> temporary path; commit() renames them all. Without
// commit (an error), the destructor removes the temporaries and any folder it created.
class OutputSet {
 public:
  OutputSet() = default;
  OutputSet(const OutputSet&) = delete;
  OutputSet& operator=(const OutputSet&) = delete;
  ~OutputSet();
  // Creates `dir` (and parents) when missing, remembering it for the rollback.
  void make_dir(const std::string& dir);
  // A temporary path next to `final_path` with the same extension; throws when the folder is
  // missing or when the same final path was staged twice.
  std::string stage(const std::string& final_path);
  void commit();
  const std::vector<std::string>& files() const { return finals_; }

 private:
  std::vector<std::string> finals_, temps_, created_dirs_;
  bool committed_ = false;
};

// A map by extension: ".png" = 16-bit displacement (encoding as given); ".exr" = float channels
// "Y" = x * 0.914 (the project's EXR convention, read back by prep::read_dpmap) and, when df is
// given, "DF" = the distance channel x_s in [-0.1, 0] as G produced it.
void write_map(const std::string& path, const cv::Mat& disp, const cv::Mat& df = cv::Mat(),
               prep::DpmapEncoding enc = prep::DpmapEncoding::Exact);
// Reads one float channel of an EXR ("Y", "DF").
cv::Mat read_exr(const std::string& path, const std::string& channel);

// An animation of 8-bit BGR frames (all the same size) by extension: ".gif" (ours, one adaptive
// 256-colour palette, loops), ".avi" (MJPG), ".mp4" (mp4v; errors clearly when this OpenCV build
// cannot write it).
void write_animation(const std::string& path, const std::vector<cv::Mat>& frames, double fps);
// Minimal GIF89a writer (LZW, global palette from k-means over all frames, NETSCAPE loop).
void write_gif(const std::string& path, const std::vector<cv::Mat>& frames, double fps);

}  // namespace semm::edit
