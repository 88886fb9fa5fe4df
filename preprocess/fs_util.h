// Small file-system helpers shared by the preprocess writers: every file is written to a
// temporary name in its destination folder and renamed into place, so readers never see a
// half-written file and a failed write leaves nothing behind.
#pragma once

#include <functional>
#include <string>

namespace semm::prep {

// Calls write(tmp_path) with a unique temporary path next to `path` (same extension, so
// extension-driven writers such as cv::imwrite pick the right format), then renames it to
// `path`. On any exception, or when write returns false, the temporary file is removed and a
// std::runtime_error naming `path` is thrown.
void write_atomically(const std::string& path, const std::function<bool(const std::string&)>& write);

// Writes `text` to `path` atomically.
void write_text_file(const std::string& path, const std::string& text);

// Throws "<path>: file not found" when `path` is not a regular file.
void require_file(const std::string& path);

}  // namespace semm::prep
