"""Writes float32 tensors as a safetensors file (the format semm's loaders read), atomically:
a temporary file in the same folder, then a rename. Shared by the converters."""
import json
import os
import struct


def write_safetensors(dst, tensors, metadata):
    """tensors: list of (name, torch tensor) in file order; metadata: dict of str -> str."""
    header, blobs, off = {"__metadata__": metadata}, [], 0
    for name, t in tensors:
        b = t.detach().to("cpu").float().contiguous().numpy().astype("<f4").tobytes()
        header[name] = {"dtype": "F32", "shape": list(t.shape), "data_offsets": [off, off + len(b)]}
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
    return len(tensors)
