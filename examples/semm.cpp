// The `semm` command: every subcommand is a library call (semm/cli.h, preprocess/commands.h).
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include "preprocess/commands.h"
#include "semm/cli.h"
#include "semm/distributed.h"

namespace {
struct Command {
  const char* name;
  int (*fn)(int, char**);
  const char* summary;
};
const Command kCommands[] = {
    {"train", semm::cli::cmd_train, "train SEMM on FaceScape-layout data or a synthetic set"},
    {"demo", semm::cli::cmd_demo, "synthetic data, a short training run, and every edit, in one folder"},
    {"reconstruct", semm::cli::cmd_reconstruct, "encode + decode a displacement map (and its line map)"},
    {"edit-expression", semm::cli::cmd_edit_expression, "move a face to a key expression or blendshape weights"},
    {"interpolate", semm::cli::cmd_interpolate, "frames from the input to a target expression"},
    {"animate", semm::cli::cmd_animate, "drive the wrinkles with a FaceScape blendshape clip"},
    {"edit-age", semm::cli::cmd_edit_age, "age a face (16..68 years)"},
    {"age-progression", semm::cli::cmd_age_progression, "frames from 16 to 68 years"},
    {"edit-lines", semm::cli::cmd_edit_lines, "draw / erase wrinkle lines and regenerate"},
    {"render", semm::cli::cmd_render, "shaded rendering of a displacement map"},
    {"displace-mesh", semm::cli::cmd_displace_mesh, "apply a displacement map to a UV-mapped OBJ"},
    {"convert", semm::prep::cmd_convert, "convert displacement maps between 16-bit PNG and EXR"},
    {"extract-lines", semm::prep::cmd_extract_lines, "wrinkle lines of a displacement map (no network)"},
    {"distance-field", semm::prep::cmd_distance_field, "truncated distance field of a line map"},
    {"make-synthetic", semm::prep::cmd_make_synthetic, "write a synthetic FaceScape-layout dataset"},
};

void usage(FILE* f) {
  std::fprintf(f, "usage: semm <command> [options]   (semm <command> --help for its options)\n\ncommands:\n");
  for (const auto& c : kCommands) std::fprintf(f, "  %-16s %s\n", c.name, c.summary);
  std::fprintf(f, "\nenvironment: SEMM_DEVICE=<platform>:<device>|gpu|cpu|<name>  SEMM_KERNELS=cpu|gpu  SEMM_QUIET=1\n");
}
}  // namespace

int run(int argc, char** argv);

int main(int argc, char** argv) {
  semm::Comm::init(&argc, &argv);  // under mpirun; a no-op otherwise
  int rc = run(argc, argv);
  semm::Comm::finalize();
  return rc;
}

int run(int argc, char** argv) {
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
    usage(stdout);
    return argc < 2 ? 2 : 0;
  }
  for (const auto& c : kCommands)
    if (c.name == std::string(argv[1])) {
      try {
        return c.fn(argc - 1, argv + 1);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "semm %s: %s\n", c.name, e.what());
        return 1;
      }
    }
  std::fprintf(stderr, "semm: unknown command '%s'\n", argv[1]);
  usage(stderr);
  return 2;
}
