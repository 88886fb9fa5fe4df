#!/usr/bin/env python3
"""Convert an original SEMM checkpoint (latest_checkpoint.pth: a plain state dict with keys E.*, G.*,
D.*, TExp.*, TAge.*) into the safetensors file the C++ library loads.

The .pth carries no configuration, so it is inferred from the tensor shapes and stored in the
safetensors metadata. Buffers (blur kernels, D.age_cluster, num_discriminator_iters, roi_mask,
lpips_loss.*) are dropped: the library rebuilds them.

usage: convert_checkpoint.py <in.pth> <out.safetensors>
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from safetensors_write import write_safetensors  # noqa: E402


def fail(msg):
    sys.stderr.write("convert_checkpoint: %s\n" % msg)
    sys.exit(1)


def is_buffer(k):
    return (k.endswith(".kernel") or k in ("D.age_cluster", "num_discriminator_iters", "roi_mask")
            or k.startswith("lpips_loss."))


def infer_config(sd, path):
    def shape(k):
        if k not in sd:
            fail("%s: not a SEMM checkpoint (no tensor '%s')" % (path, k))
        return list(sd[k].shape)

    e0 = shape("E.FromRGB.Conv.weight")[0]          # nc(0) = round(32 * capacity)
    g5 = shape("G.ToRGB.conv.weight")[2]            # nf(5) = int(128 * capacity)
    d256 = shape("D.stylegan2_D.convs.0.Conv.weight")[0]  # int(64 * 2 * capacity)
    d4 = shape("D.stylegan2_D.final_conv.Conv.weight")[0]
    e_max = max(v.shape[0] for k, v in sd.items() if k.startswith("E.") and k.endswith("Conv.weight"))
    n_sp = sum(1 for k in sd if k.startswith("E.DownToSpatialCode.") and k.endswith("conv1.Conv.weight"))
    n_gl = sum(1 for k in sd if k.startswith("E.DownToGlobalCode.") and k.endswith(".Conv.weight"))
    n_head = sum(1 for k in sd if k.startswith("G.HeadResnetBlock") and k.endswith("conv1.conv.weight"))
    n_t = sum(1 for k in sd if k.startswith("TExp.mapping.layers.") and k.endswith(".weight"))
    meta = {
        "config": "converted",
        "input_nc": str(shape("E.FromRGB.Conv.weight")[1]),
        "crop_size": str(256),
        "spatial_code_ch": str(shape("E.ToSpatialCode.1.Conv.weight")[0]),
        "global_code_ch": str(shape("E.ToGlobalCode.0.weight")[0]),
        "netE_scale_capacity": repr(e0 / 32.0),
        "netE_nc_max": str(e_max),
        "netE_num_downsampling_sp": str(n_sp),
        "netE_num_downsampling_gl": str(n_gl),
        "netG_scale_capacity": repr(g5 / 128.0),
        "netG_num_base_resnet_layers": str(n_head),
        "netD_scale_capacity": repr(d256 / 128.0),
        "netD_cap_4x4_8x8": str(d4),
        "netTExp_feature_dim": str(shape("TExp.mapping.layers.0.weight")[0]),
        "netTAge_feature_dim": str(shape("TAge.mapping.layers.0.weight")[0]),
        "t_num_layers": str(n_t),
        "format": "semm-cpp",
        "converted_from": os.path.basename(path),
    }
    return meta


def main():
    if len(sys.argv) != 3 or sys.argv[1] in ("-h", "--help"):
        sys.stderr.write(__doc__)
        sys.exit(0 if len(sys.argv) == 2 else 2)
    src, dst = sys.argv[1], sys.argv[2]
    try:
        import torch
    except ImportError:
        fail("PyTorch is needed to read .pth files (Debian: apt-get install python3-torch)")
    if not os.path.exists(src):
        fail("%s: no such file" % src)
    try:
        sd = torch.load(src, map_location="cpu")
    except Exception as e:  # noqa: BLE001 - report any unpickling problem with the path
        fail("%s: cannot read checkpoint: %s" % (src, e))
    if isinstance(sd, dict) and "state_dict" in sd and isinstance(sd["state_dict"], dict):
        sd = sd["state_dict"]
    if not isinstance(sd, dict):
        fail("%s: expected a state dict, got %s" % (src, type(sd).__name__))
    meta = infer_config(sd, src)
    n = write_safetensors(dst, [(k, sd[k]) for k in sorted(sd) if not is_buffer(k)], meta)
    print("wrote %s: %d tensors, configuration inferred from shapes: %s" % (
        dst, n, {k: v for k, v in meta.items() if k.startswith("net") or k.endswith("_ch")}))


if __name__ == "__main__":
    main()
