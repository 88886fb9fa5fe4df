#include "test_util.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <unistd.h>

namespace semm::test {
std::string shared_dir() {
  const char* env = std::getenv("SEMM_SHARED");
  std::string p = env && *env ? env : SEMM_SHARED_DIR;
  std::error_code ec;
  if (std::filesystem::is_directory(p, ec)) return p;
  return "";
}
bool skip_without_shared(const char* what) {
  if (!shared_dir().empty()) return false;
  static std::set<std::string> said;
  if (said.insert(what).second)
    std::printf("SKIPPED (%s): ../shared is not present; set SEMM_SHARED to the folder with golden/ and data/\n", what);
  return true;
}
TempDir::TempDir(const std::string& tag) {
  static int n = 0;
  path = std::filesystem::temp_directory_path() / (tag + "_" + std::to_string(::getpid()) + "_" + std::to_string(n++));
  std::filesystem::create_directories(path);
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path, ec);
}
}  // namespace semm::test
