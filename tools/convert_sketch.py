#!/usr/bin/env python3
"""Convert the sketch-simplification weights (model_mse.pth, Simo-Serra et al., used by SEMM's
sketch/model_mse.py) into the safetensors file semm::SketchNet::load reads.

usage: convert_sketch.py <model_mse.pth> <out.safetensors>
"""
import json
import os
import struct
import sys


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
    header, blobs, off = {"__metadata__": {"format": "semm-sketch", "converted_from": os.path.basename(src)}}, [], 0
    for k in sorted(sd, key=lambda s: (int(s.split(".")[0]) if s.split(".")[0].isdigit() else 1 << 30, s)):
        b = sd[k].detach().to(torch.float32).contiguous().numpy().astype("<f4").tobytes()
        header[k] = {"dtype": "F32", "shape": list(sd[k].shape), "data_offsets": [off, off + len(b)]}
        blobs.append(b)
        off += len(b)
    h = json.dumps(header, separators=(",", ":")).encode()
    h += b" " * ((8 - (8 + len(h)) % 8) % 8)
    tmp = "%s.tmp-%d" % (dst, os.getpid())
    with open(tmp, "wb") as f:
        f.write(struct.pack("<Q", len(h)))
        f.write(h)
        for b in blobs:
            f.write(b)
    os.replace(tmp, dst)
    print("wrote %s (%d tensors)" % (dst, len(header) - 1))


if __name__ == "__main__":
    main()
