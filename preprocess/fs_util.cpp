#include "preprocess/fs_util.h"

#include <atomic>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <unistd.h>

namespace fs = std::filesystem;

namespace semm::prep {

void write_atomically(const std::string& path, const std::function<bool(const std::string&)>& write) {
  static std::atomic<unsigned> counter{0};
  const fs::path target(path);
  fs::path dir = target.parent_path();
  if (dir.empty()) dir = ".";
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw std::runtime_error(path + ": output folder " + dir.string() + " does not exist");
  // Same folder (rename is atomic within a file system) and same extension (for imwrite).
  const fs::path tmp = dir / ("." + target.stem().string() + ".tmp" + std::to_string(::getpid()) + "_" +
                              std::to_string(counter++) + target.extension().string());
  bool ok = false;
  std::string why = "write failed";
  try {
    ok = write(tmp.string());
  } catch (const std::exception& e) {
    why = e.what();
  }
  if (ok) {
    fs::rename(tmp, target, ec);
    if (!ec) return;
    why = "cannot rename temporary file: " + ec.message();
  }
  fs::remove(tmp, ec);
  throw std::runtime_error(path + ": " + why);
}

void write_text_file(const std::string& path, const std::string& text) {
  write_atomically(path, [&](const std::string& tmp) {
    std::ofstream f(tmp, std::ios::binary);
    f << text;
    f.close();
    return bool(f);
  });
}

void require_file(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw std::runtime_error(path + ": file not found");
}

}  // namespace semm::prep
