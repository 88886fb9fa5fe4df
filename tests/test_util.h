// Shared helpers for the doctest suite.
#pragma once
#include <string>

namespace semm::test {
// Absolute path of ../shared (fixtures, sample data) or "" when it is absent.
// $SEMM_SHARED overrides the path baked in at configure time.
std::string shared_dir();
// Prints a clear skip message once per reason and returns true when ../shared is missing.
bool skip_without_shared(const char* what);
}  // namespace semm::test

#define SEMM_REQUIRE_SHARED(what)                 \
  do {                                            \
    if (semm::test::skip_without_shared(what)) return; \
  } while (0)
