// Helpers the benchmarks share to run a PyTorch twin script and read its one-line JSON answer.
#pragma once
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace semm::bench {
// stdout of a shell command (empty when it cannot start)
inline std::string run(const std::string& cmd) {
  std::string out;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return out;
  char buf[4096];
  while (fgets(buf, sizeof buf, p)) out += buf;
  pclose(p);
  return out;
}
// the number after "key": in a flat JSON line; NaN when missing or null
inline double json_num(const std::string& s, const std::string& key) {
  auto p = s.find("\"" + key + "\":");
  if (p == std::string::npos) return NAN;
  const char* v = s.c_str() + p + key.size() + 3;
  while (*v == ' ') ++v;
  return std::string(v, 4) == "null" ? NAN : std::atof(v);
}
}  // namespace semm::bench
