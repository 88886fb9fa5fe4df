#!/usr/bin/env python3
"""Convert the sketch-simplification weights (model_mse.pth, Simo-Serra et al., used by SEMM's
sketch/model_mse.py) into the safetensors file semm::SketchNet::load reads.

usage: convert_sketch.py <model_mse.pth> <out.safetensors>
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from safetensors_write import write_safetensors  # noqa: E402


def main():
    if len(sys.argv) != 3:
        sys.stderr.write(__doc__)
        sys.exit(2)
    import torch
    src, dst = sys.argv[1], sys.argv[2]
    obj = torch.load(src, map_location="cpu")
    sd = obj.state_dict() if hasattr(obj, "state_dict") else obj
    if not isinstance(sd, dict):
        sys.exit("convert_sketch: %s: expected a state dict or a module" % src)
    order = sorted(sd, key=lambda s: (int(s.split(".")[0]) if s.split(".")[0].isdigit() else 1 << 30, s))
    n = write_safetensors(dst, [(k, sd[k]) for k in order],
                          {"format": "semm-sketch", "converted_from": os.path.basename(src)})
    print("wrote %s (%d tensors)" % (dst, n))


if __name__ == "__main__":
    main()
