// Sub-commands of the `semm` CLI that live in the preprocess library. argv[0] is the command
// name. Each prints usage for --help (exit 0); on bad input prints one line naming the file and
// the problem to stderr and returns non-zero, leaving no partial output file.
#pragma once

namespace semm::prep {

// semm convert <in.png|in.exr> <out.png|out.exr>
int cmd_convert(int argc, char** argv);
// semm extract-lines <displacement.png|.exr> <lines.png> [--mask-face[=front_mask_inverted.png]]
int cmd_extract_lines(int argc, char** argv);
// semm distance-field <lines.png> <df.exr|df.png>   (t = min(d/H, 0.05)/0.05 in [0, 1];
// EXR: float channel Y; PNG: 16-bit round(t·65535))
int cmd_distance_field(int argc, char** argv);
// semm make-synthetic <out_dir> [--ids N] [--seed S]
int cmd_make_synthetic(int argc, char** argv);

}  // namespace semm::prep
