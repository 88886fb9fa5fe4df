#!/usr/bin/env python3
"""PyTorch twin of the SEMM encoder + generator (spec §2-§4), written from the spec independently
of the C++ code. It loads our safetensors weights and fixed noise, checks that its output equals the
C++ output, and times encode+decode with the same thread count.

usage: torch_twin.py --weights W.safetensors --noise N.safetensors --input x.f32 --ours y.f32
                     --batch B --threads T --reps R
prints one JSON line: {"ms": ..., "max_abs_err": ..., "max_abs_ref": ...}
"""
import argparse
import json
import math
import struct
import time

import numpy as np
import torch
import torch.nn.functional as F

SQRT2 = math.sqrt(2.0)


def read_safetensors(path):
    with open(path, "rb") as f:
        data = f.read()
    n = struct.unpack("<Q", data[:8])[0]
    header = json.loads(data[8:8 + n])
    meta = header.pop("__metadata__", {})
    out = {}
    for k, v in header.items():
        b, e = v["data_offsets"]
        out[k] = torch.from_numpy(np.frombuffer(data[8 + n + b:8 + n + e], dtype="<f4").reshape(v["shape"]).copy())
    return meta, out


def lrelu(x):
    return F.leaky_relu(x, 0.2) * SQRT2


def blur(x, k1d, p0, p1, up=1.0, reflect=False):
    k = torch.tensor(k1d, dtype=torch.float32)
    k = torch.outer(k, k)
    k = k / k.sum() * up * up
    c = x.shape[1]
    x = F.pad(x, (p0, p1, p0, p1), mode="reflect" if reflect else "constant")
    return F.conv2d(x, k.flip([0, 1]).expand(c, 1, *k.shape).contiguous(), groups=c)


class Net:
    def __init__(self, p, meta, noise):
        self.p, self.noise = p, noise
        self.n_sp = int(meta["netE_num_downsampling_sp"])
        self.n_gl = int(meta["netE_num_downsampling_gl"])
        self.n_head = int(meta["netG_num_base_resnet_layers"])

    def linear(self, pre, x, lr_mul=1.0, act=False):
        w = self.p[pre + ".weight"]
        y = x @ (w * (lr_mul / math.sqrt(w.shape[1]))).t()
        b = self.p[pre + ".bias"] * lr_mul
        return lrelu(y + b) if act else y + b

    def conv_layer(self, pre, x, k=3, down=False, blur_k=(1, 3, 3, 1), act=True, pad=None, reflect=False, bias=True):
        w = self.p[pre + ".Conv.weight"]
        w = w / math.sqrt(w.shape[1] * w.shape[2] * w.shape[3])
        stride, padding = 1, 0
        if down:
            pp = pad if pad is not None else len(blur_k) - 2 + (k - 1)
            x = blur(x, blur_k, (pp + 1) // 2, pp // 2, reflect=reflect)
            stride = 2
        else:
            padding = k // 2 if pad is None else pad
            if reflect and padding:
                x = F.pad(x, (padding,) * 4, mode="reflect")
                padding = 0
        cb = self.p.get(pre + ".Conv.bias") if (bias and not act) else None
        y = F.conv2d(x, w, cb, stride=stride, padding=padding)
        if act:
            y = lrelu(y + self.p[pre + ".Act.bias"].view(1, -1, 1, 1)) if bias else lrelu(y)
        return y

    def resblock(self, pre, x, blur_k, reflect):
        y = self.conv_layer(pre + ".conv1", x, reflect=reflect)
        y = self.conv_layer(pre + ".conv2", y, down=True, blur_k=blur_k, reflect=reflect)
        s = self.conv_layer(pre + ".skip", x, k=1, down=True, blur_k=blur_k, act=False, bias=False)
        return (y + s) / SQRT2

    def encode(self, x):
        h = self.conv_layer("E.FromRGB", x, k=1)
        for i in range(self.n_sp):
            h = self.resblock("E.DownToSpatialCode.ResBlockDownBy%d" % (1 << i), h, (1, 2, 1), True)
        sp = self.conv_layer("E.ToSpatialCode.0", h, k=1)
        sp = self.conv_layer("E.ToSpatialCode.1", sp, k=1, act=False)
        g = h
        for i in range(self.n_gl):
            g = self.conv_layer("E.DownToGlobalCode.ConvLayerDownBy%d" % (1 << (self.n_sp + i)), g, down=True,
                                blur_k=(1,), pad=0)
        gl = self.linear("E.ToGlobalCode.0", g.mean(dim=(2, 3)))
        return normalize(sp), normalize(gl)

    def modconv(self, pre, x, style, demod, up):
        w = self.p[pre + ".weight"][0]
        s = self.linear(pre + ".modulation", style)
        if demod:
            s = s * torch.rsqrt(s.pow(2).mean(dim=1, keepdim=True) + 1e-8)
        x = x * s[:, :, None, None]
        w = w / math.sqrt(w.shape[1] * w.shape[2] * w.shape[3])
        if demod:
            w = w * torch.rsqrt(w.pow(2).sum(dim=(1, 2, 3), keepdim=True) + 1e-8)
        if up:
            y = F.conv_transpose2d(x, w.transpose(0, 1), stride=2)
            return blur(y, (1, 3, 3, 1), 1, 1, up=2.0)
        return F.conv2d(x, w, padding=w.shape[-1] // 2)

    def styled(self, pre, x, style, up):
        y = self.modconv(pre + ".conv", x, style, True, up)
        y = y + self.p[pre + ".noise.weight"].view(1, 1, 1, 1) * self.noise[pre + ".noise"]
        return lrelu(y + self.p[pre + ".activate.bias"].view(1, -1, 1, 1))

    def decode(self, sp, gl):
        sp, gl = normalize(sp), normalize(gl)
        x = sp * self.linear("G.SpatialCodeModulation.scale", gl)[:, :, None, None] + \
            self.linear("G.SpatialCodeModulation.bias", gl)[:, :, None, None]
        for i in range(self.n_head):
            pre = "G.HeadResnetBlock%d" % i
            skip = self.conv_layer(pre + ".skip", x, k=1, act=False, bias=False) if pre + ".skip.Conv.weight" in self.p else x
            x = (skip + self.styled(pre + ".conv2", self.styled(pre + ".conv1", x, gl, False), gl, False)) / SQRT2
        res = x.shape[2] * 2
        while res <= 256:
            pre = "G.UpsamplingResBlock%d" % res
            skip = self.conv_layer(pre + ".skip", x, k=1) if pre + ".skip.Conv.weight" in self.p else x
            skip = F.interpolate(skip, scale_factor=2, mode="bilinear", align_corners=False)
            x = (skip + self.styled(pre + ".conv2", self.styled(pre + ".conv1", x, gl, True), gl, False)) / SQRT2
            res *= 2
        y = self.modconv("G.ToRGB.conv", x, gl, False, False) + self.p["G.ToRGB.bias"]
        return torch.cat([y[:, :1].clamp(-0.1, 0.0), y[:, 1:]], dim=1)


def normalize(v):
    return v * torch.rsqrt(v.pow(2).sum(dim=1, keepdim=True) + 1e-8)


def main():
    a = argparse.ArgumentParser()
    for k in ("weights", "noise", "input", "ours"):
        a.add_argument("--" + k, required=True)
    a.add_argument("--batch", type=int, default=1)
    a.add_argument("--threads", type=int, default=2)
    a.add_argument("--reps", type=int, default=3)
    o = a.parse_args()
    torch.set_num_threads(o.threads)
    meta, p = read_safetensors(o.weights)
    _, noise = read_safetensors(o.noise)
    net = Net(p, meta, noise)
    x = torch.from_numpy(np.fromfile(o.input, dtype="<f4").reshape(o.batch, 2, 256, 256).copy())
    ours = np.fromfile(o.ours, dtype="<f4").reshape(o.batch, 2, 256, 256)
    with torch.no_grad():
        y = net.decode(*net.encode(x))  # warm-up and check
        best = 1e30
        for _ in range(o.reps):
            t = time.perf_counter()
            net.decode(*net.encode(x))
            best = min(best, time.perf_counter() - t)
    err = float(np.abs(y.numpy() - ours).max())
    print(json.dumps({"ms": best * 1e3, "max_abs_err": err, "max_abs_ref": float(np.abs(y.numpy()).max()),
                      "torch": torch.__version__, "threads": torch.get_num_threads()}))


if __name__ == "__main__":
    main()
