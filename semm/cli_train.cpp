#include <cstdio>

#include "semm/cli.h"

namespace semm::cli {
// Placeholders until the trainer lands (issue: training).
int cmd_train(int, char**) {
  std::fprintf(stderr, "semm train: not available in this build yet\n");
  return 1;
}
int cmd_demo(int, char**) {
  std::fprintf(stderr, "semm demo: not available in this build yet\n");
  return 1;
}
}  // namespace semm::cli
