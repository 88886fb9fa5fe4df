// The `semm` command's subcommands. Each takes (argc, argv) with argv[0] = the subcommand name,
// prints --help, and on bad input prints one clear line to stderr and returns non-zero without
// leaving partial output files.
#pragma once

namespace semm::cli {

// editing and animation (semm/cli_edit.cpp)
int cmd_reconstruct(int argc, char** argv);
int cmd_edit_expression(int argc, char** argv);
int cmd_interpolate(int argc, char** argv);
int cmd_animate(int argc, char** argv);
int cmd_edit_age(int argc, char** argv);
int cmd_age_progression(int argc, char** argv);
int cmd_edit_lines(int argc, char** argv);
int cmd_render(int argc, char** argv);
int cmd_displace_mesh(int argc, char** argv);

// training (semm/cli_train.cpp)
int cmd_train(int argc, char** argv);
int cmd_demo(int argc, char** argv);

}  // namespace semm::cli
