// One `semm <editing command>` as a library call: inputs, model, edits and every output file.
// The CLI (semm/cli_edit.cpp) only parses argv into a Job and calls run_job, so a library call
// and the command line give identical files.
//
// Outputs:
//  * single-result commands (reconstruct, edit-expression --to/--weights, edit-age, edit-lines):
//    `output` is a file, .png (16-bit, `encoding`) or .exr (float channels Y = x·0.914 and
//    DF = distance channel). Next to it: <stem>_lines.png (reconstruct: lines extracted from the
//    reconstruction; edit-lines: the edited line map), with `render` <stem>_render.png, with
//    `sheet` <stem>_sheet.png (input | reconstruction | result).
//  * sequences (edit-expression --all, interpolate, animate, age-progression): `output` is a
//    folder (created): <name>.<ext> for --all (the 20 expression names), frame_NNN.<ext>
//    otherwise, for each ext in `formats`; with `render` <name>_render.png; an animation of the
//    shaded frames (`video`, default <folder>/sequence.gif, "none" = no animation); with `sheet`
//    sheet.png (input | reconstruction | up to 12 evenly spaced results).
//  Every file is written under a temporary name and renamed at the end: on error none remain.
#pragma once

#include <string>
#include <vector>

#include "preprocess/map_io.h"
#include "semm/editing.h"
#include "semm/render.h"

namespace semm::edit {

enum class Command { Reconstruct, EditExpression, Interpolate, Animate, EditAge, AgeProgression, EditLines };
const char* command_name(Command c);

struct Job {
  Command command = Command::Reconstruct;
  std::string input;        // displacement map (16-bit PNG or EXR)
  std::string output;       // file or folder, see above
  InputOptions in;          // --lines, --mask
  ModelOptions model;       // --checkpoint, --noise, --noise-seed
  LatentEdit edit;          // --to / --weights / --age, composed (expression, then age)
  bool all_expressions = false;  // edit-expression --all
  int frames = 30;               // interpolate, age-progression
  std::string clip;              // animate
  bool fs_pro = true;            // animate: the use_fs_pro tweaks of spec §11.5
  int max_frames = -1;           // animate: -1 = the original's per-clip range
  std::string draw, erase;       // edit-lines stroke masks (either may be empty)
  std::vector<std::string> formats = {".png"};  // sequences
  prep::DpmapEncoding encoding = prep::DpmapEncoding::Exact;
  bool render = false, sheet = false;
  render::RenderOptions render_options;
  std::string video;   // sequences: "" = <folder>/sequence.gif, "none", or a .gif/.avi/.mp4 path
  double fps = 0;      // 0 = 15 (30 for animate), as the original's ffmpeg calls
  int decode_chunk = 8;
};

// Checks the job without touching the model (paths, sizes of options, edit ranges); throws a
// one-line std::exception naming the file or option.
void validate(const Job& job);
// Runs the job and returns the files written. `model` may be given to reuse a loaded model
// (job.model is then ignored).
std::vector<std::string> run_job(const Job& job, const Model* model = nullptr);

}  // namespace semm::edit
