#include <cstdio>

#include "semm/cli.h"

namespace semm::cli {
// Placeholders until the editing commands land (issue: editing and animation).
#define SEMM_PENDING(fn, name)                                              \
  int fn(int, char**) {                                                     \
    std::fprintf(stderr, "semm " name ": not available in this build yet\n"); \
    return 1;                                                               \
  }
SEMM_PENDING(cmd_reconstruct, "reconstruct")
SEMM_PENDING(cmd_edit_expression, "edit-expression")
SEMM_PENDING(cmd_interpolate, "interpolate")
SEMM_PENDING(cmd_animate, "animate")
SEMM_PENDING(cmd_edit_age, "edit-age")
SEMM_PENDING(cmd_age_progression, "age-progression")
SEMM_PENDING(cmd_edit_lines, "edit-lines")
SEMM_PENDING(cmd_render, "render")
SEMM_PENDING(cmd_displace_mesh, "displace-mesh")
}  // namespace semm::cli
