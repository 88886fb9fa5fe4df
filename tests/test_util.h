// Shared helpers for the doctest suite.
#pragma once
#include <filesystem>
#include <iterator>
#include <string>

namespace semm::test {
// Absolute path of ../shared (fixtures, sample data) or "" when it is absent.
// $SEMM_SHARED overrides the path baked in at configure time.
std::string shared_dir();
// Prints a clear skip message once per reason and returns true when ../shared is missing.
bool skip_without_shared(const char* what);

// A fresh folder under the system temp dir, removed with everything in it on destruction.
struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& tag = "semm_test");
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string str() const { return path.string(); }
  std::string operator/(const std::string& f) const { return (path / f).string(); }
  size_t count() const {
    return size_t(std::distance(std::filesystem::directory_iterator(path), std::filesystem::directory_iterator()));
  }
};
}  // namespace semm::test

#define SEMM_REQUIRE_SHARED(what)                 \
  do {                                            \
    if (semm::test::skip_without_shared(what)) return; \
  } while (0)
