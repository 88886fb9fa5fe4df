// Small argument helpers shared by the `semm` subcommands.
#pragma once
#include <stdexcept>
#include <string>

namespace semm::cli {

inline bool wants_help(int argc, char** argv) {
  for (int i = 1; i < argc; ++i)
    if (std::string(argv[i]) == "--help" || std::string(argv[i]) == "-h") return true;
  return false;
}

// The whole string must be a number: "3x" or "" is an error naming the flag.
inline double parse_double(const std::string& flag, const std::string& v) {
  size_t used = 0;
  double d = 0;
  try {
    d = std::stod(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != v.size() || v.empty()) throw std::invalid_argument(flag + " expects a number, got '" + v + "'");
  return d;
}

inline long parse_int(const std::string& flag, const std::string& v, long lo, long hi) {
  size_t used = 0;
  long d = 0;
  try {
    d = std::stol(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != v.size() || v.empty() || d < lo || d > hi)
    throw std::invalid_argument(flag + " expects an integer " + std::to_string(lo) + ".." + std::to_string(hi) + ", got '" +
                                v + "'");
  return d;
}

}  // namespace semm::cli
