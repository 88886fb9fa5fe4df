#!/usr/bin/env python3
"""PyTorch CPU twin of ONE SEMM training iteration (spec §8.1-§8.6), written from the spec
independently of the C++ code: a generator step (E, G, T_exp, T_age; every loss term of §8.3), a
discriminator step (§8.4) and an exact lazy-R1 step (§8.5, double backward), each followed by its
Adam step (§1.4: G-side lr 0.002, betas (0, 0.99); D lr 0.002*16/17, betas (0, 0.99^(16/17)); eps
1e-8; T_age is in the generator optimizer, as this project decided).

It builds on bench/torch_twin.py (E and G forward, safetensors reader, conv/blur/modconv helpers)
and adds D (§5), T_exp / T_age (§6), the losses and the optimizers.

usage:
  torch_train_twin.py --weights W.safetensors --pairs P [--threads 2] [--seed S] [--r1]
      one warm-up-free iteration on a random batch of 2P maps with fresh N(0,1) noise; prints one
      JSON line {"g_step_s", "d_step_s", "r1_step_s", "iteration_s" = g + d + r1/16,
      "peak_rss_gib", "torch", "threads", ...}. Without --r1 the R1 step is skipped
      (r1_step_s null, iteration_s = g + d). *_cpu_s: the process CPU time of each step (all
      threads); well below threads x wall time means the machine was busy with something else.
      Denormal floats are flushed to zero (torch.set_flush_denormal) unless --keep-denormals:
      should a gradient underflow into the denormal range, x86 arithmetic on it is very slow (D's
      backward at the paper widths with 1e-40-sized upstream gradients: 35-55 s instead of 0.6 s),
      which would time the number format, not the implementation. It changes no result above 1e-38.
  torch_train_twin.py --check-golden DIR [--threads 2]
      DIR = golden/small: the original's weights, batch, fixed noise maps and random ages; prints
      every loss term, the totals, R1, gradients and one Adam step against the fixture, and the worst
      relative difference (exit status 1 above 1e-3). Same denormal setting as above.
"""
import argparse
import json
import os
import resource
import sys
import time

import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from torch_twin import Net, lrelu, read_safetensors  # noqa: E402

N_EXP, N_AGE = 20, 7
T_LR_MUL = 0.01
D_PRE = "D.stylegan2_D."

# §9.6: the 20 key expressions as 29-d condition vectors {index: value} (order = FaceScape's exp_list)
EXP29 = [
    {}, {15: 0.6, 16: 0.6}, {9: 0.7}, {4: 1, 5: 1, 19: 0.3, 20: 0.3}, {10: 1}, {11: 1}, {12: 1}, {23: 1},
    {24: 1}, {17: 1, 18: 1}, {14: 0.6, 25: 1}, {21: 1}, {22: 1}, {4: 0.5, 5: 0.5, 19: 0.8, 20: 0.8},
    {9: 0.23, 13: 0.8, 14: 0.6}, {15: 0.5, 16: 0.5, 25: 1, 27: 1, 28: 1}, {26: 1}, {0: 1, 1: 1},
    {2: 0.8, 3: 0.8, 6: 0.4, 7: 0.4, 8: 0.4}, {4: 1, 5: 1},
]


def exp_table():
    t = np.zeros((N_EXP, 29), dtype=np.float32)
    for i, row in enumerate(EXP29):
        for k, v in row.items():
            t[i, k] = v
    return t


class TrainNet(Net):
    """E and G from torch_twin.Net, plus D, T_exp, T_age. noise: dict of fixed (1,1,H,W) maps
    (broadcast over the batch), or None for a fresh N(0,1) draw of shape (B,1,H,W) per call."""

    def __init__(self, p, meta, noise=None):
        super().__init__(p, meta, noise)
        self.exp_rows = torch.from_numpy(exp_table())
        ac = p.get("D.age_cluster")
        self.age_centres = ac.reshape(-1) if ac is not None else (torch.arange(N_AGE, dtype=torch.float32) + 0.5) / N_AGE
        self.n_d = 0
        while D_PRE + "convs.%d.conv1.Conv.weight" % (self.n_d + 1) in p:
            self.n_d += 1

    # G's StyledConv: fixed map, or fresh noise per forward (training, §2.7)
    def styled(self, pre, x, style, up):
        y = self.modconv(pre + ".conv", x, style, True, up)
        n = self.noise[pre + ".noise"] if self.noise is not None else \
            torch.randn(y.shape[0], 1, y.shape[2], y.shape[3])
        y = y + self.p[pre + ".noise.weight"].view(1, 1, 1, 1) * n
        return lrelu(y + self.p[pre + ".activate.bias"].view(1, -1, 1, 1))

    # §5: StyleGAN2 discriminator without minibatch-stddev; features = outputs of convs.0..6
    def discriminate(self, x, label, feats=False):
        fs = []
        h = self.conv_layer(D_PRE + "convs.0", x, k=1)
        fs.append(h)
        for i in range(1, self.n_d + 1):
            h = self.resblock(D_PRE + "convs.%d" % i, h, (1, 3, 3, 1), False)
            fs.append(h)
        h = self.conv_layer(D_PRE + "final_conv", h)
        h = self.linear(D_PRE + "final_linear.0", h.flatten(1), act=True)
        logits = self.linear(D_PRE + "final_linear.1", h)
        ei, ai = self.heads(label)
        ar = torch.arange(x.shape[0])
        pe = logits[:, :N_EXP][ar, ei]
        pa = logits[:, N_EXP:N_EXP + N_AGE][ar, ai]
        return pe, pa, logits, fs

    def heads(self, label):
        lab = label.detach()
        d = (lab[:, None, :29] - self.exp_rows[None]).abs().amax(dim=2)  # (B, 20)
        dm, ei = d.min(dim=1)
        if float(dm.max()) > 1e-6:
            raise ValueError("label rows are not among the 20 key expressions")
        ai = (lab[:, 29:30] - self.age_centres[None]).abs().argmin(dim=1)
        return ei, ai

    # §6 MappingNetwork: cond concatenated before every layer, EqualLinear lr_mul 0.01 + lrelu_g on all
    def mapping(self, pre, h, cond):
        i = 0
        while pre + ".layers.%d.weight" % i in self.p:
            h = self.linear(pre + ".layers.%d" % i, torch.cat([h, cond], dim=1), lr_mul=T_LR_MUL, act=True)
            i += 1
        return h

    def t_exp(self, sp, gl, label):
        return sp + self.mapping("TExp.mapping", sp.flatten(1), label[:, :29]).view(sp.shape), gl

    def t_age(self, sp, gl, age):
        sp2 = sp + self.mapping("TAge.mapping", sp.flatten(1), age).view(sp.shape)
        return sp2, gl + self.mapping("TAge.mapping_global", gl, age)


def swap(t):
    return t.view(t.shape[0] // 2, 2, *t.shape[1:]).flip(1).reshape(t.shape)


def l1(a, b):
    return (a - b).abs().mean()


def fm(fa, fb):
    return sum(l1(a, b.detach()) for a, b in zip(fa, fb)) / len(fa)


def gan(pe, pa, sign):  # per sample softplus(sign*De) + softplus(sign*Da)
    return F.softplus(sign * pe) + F.softplus(sign * pa)


def with_age(label, age):
    return torch.cat([label[:, :29], age], dim=1)


def generator_losses(net, X, Y, L, r_age):
    """§8.2-§8.3: every term (per-sample vectors for the GAN terms), total = sum of means."""
    B = X.shape[0]
    h = B // 2
    Xh, Lh = X[:h], L[:h]
    with torch.no_grad():
        _, _, _, f_real_half = net.discriminate(Xh, Lh, True)
        _, _, _, f_real_swap = net.discriminate(Y, L, True)
    sp, gl = net.encode(X)
    t = {}
    rec = net.decode(sp[:h], gl[:h])
    pe, pa, _, f = net.discriminate(rec, Lh, True)
    t["G_L1"] = l1(rec[:, 0], Xh[:, 0])
    t["G_L1_dpmap"] = l1(rec[:, 1], Xh[:, 1])
    t["G_GAN_rec"] = 0.25 * gan(pe, pa, -1)
    t["G_FM"] = 20 * fm(f, f_real_half)
    mix = net.decode(*net.t_exp(swap(sp), swap(gl), L))
    pe, pa, _, f = net.discriminate(mix, L, True)
    t["G_L1_mix"] = l1(mix[:, 0], Y[:, 0])
    t["G_GAN_mix"] = 0.5 * gan(pe, pa, -1)
    t["G_FM_mix"] = 20 * fm(f, f_real_swap)
    mix_age = net.decode(*net.t_age(sp, gl, r_age))
    pe, pa, _, _ = net.discriminate(mix_age, with_age(L, r_age))
    t["G_GAN_mix_age"] = 0.5 * gan(pe, pa, -1)
    cyc = net.decode(*net.t_age(*net.encode(mix_age), L[:, 29:30]))
    _, _, _, f = net.discriminate(cyc[:h], Lh, True)
    t["G_L1_cyc"] = l1(cyc[:, 0], X[:, 0])
    t["G_L1_cyc_dpmap"] = l1(cyc[:, 1], X[:, 1])
    t["G_FM_mix_age"] = 20 * fm(f, f_real_half)
    X_mix = torch.cat([X[:, 0:1], swap(X[:, 1:2])], dim=1)
    mix_seg = net.decode(*net.encode(X_mix))
    pe, pa, _, _ = net.discriminate(mix_seg, L)
    t["G_L1_seg"] = 50 * l1(mix_seg[:, 0], X_mix[:, 0])
    t["G_GAN_mix_seg"] = 0.5 * gan(pe, pa, -1)
    return t, sum(v.mean() for v in t.values())


def discriminator_losses(net, X, Y, L, r_age):
    """§8.4: fakes from the frozen G side (no graph), fresh random target age r_age."""
    B = X.shape[0]
    h = B // 2
    with torch.no_grad():
        sp, gl = net.encode(X)
        rec = net.decode(sp[:h], gl[:h])
        mix = net.decode(*net.t_exp(swap(sp), swap(gl), L))
        mix_age = net.decode(*net.t_age(sp, gl, r_age))
        X_mix = torch.cat([X[:, 0:1], swap(X[:, 1:2])], dim=1)
        mix_seg = net.decode(*net.encode(X_mix))
    t = {}
    pe, pa, _, _ = net.discriminate(X, L)
    t["D_real"] = 1.0 * gan(pe, pa, -1)
    for name, img, lab in (("D_rec", rec, L[:h]), ("D_mix", mix, L), ("D_mix_age", mix_age, with_age(L, r_age)),
                           ("D_mix_seg", mix_seg, L)):
        pe, pa, _, _ = net.discriminate(img, lab)
        t[name] = 0.25 * gan(pe, pa, 1)
    return t, sum(v.mean() for v in t.values())


def r1_penalty(net, X, L):
    """§8.5: per-sample 5*||d(0.5*sum(De + Da))/dx||^2, graph kept for the double backward."""
    x = X.detach().requires_grad_(True)
    pe, pa, _, _ = net.discriminate(x, L)
    g, = torch.autograd.grad(0.5 * (pe.sum() + pa.sum()), x, create_graph=True)
    return 5.0 * g.pow(2).sum(dim=(1, 2, 3))


def optimizers(p, g_names, d_names):
    c = 16.0 / 17.0
    opt_g = torch.optim.Adam([p[n] for n in g_names], lr=0.002, betas=(0.0, 0.99), eps=1e-8)
    opt_d = torch.optim.Adam([p[n] for n in d_names], lr=0.002 * c, betas=(0.0, 0.99 ** c), eps=1e-8)
    return opt_g, opt_d


def set_grad(p, names, on):
    for n in names:
        p[n].requires_grad_(on)


def is_param(n):
    return n.split(".")[0] in ("E", "G", "D", "TExp", "TAge") and not n.endswith(".kernel") and n != "D.age_cluster"


# ---------------------------------------------------------------------------------------------
# golden check

def load_fixture(d):
    with open(os.path.join(d, "manifest.json")) as f:
        man = json.load(f)
    ent = {t["name"]: t for t in man["tensors"] if t.get("file")}

    def get(name):
        t = ent[name]
        return torch.from_numpy(np.fromfile(os.path.join(d, t["file"]), dtype="<f4").reshape(t["shape"]).copy())
    return man, ent, get


class Worst:
    def __init__(self):
        self.rel, self.name, self.rows = 0.0, "", []

    def check(self, name, got, want, floor=0.0, count=True, show=True):
        got = got.detach().double().reshape(-1)
        want = want.double().reshape(-1)
        scale = max(float(want.abs().max()), floor)
        diff = float((got - want).abs().max())
        rel = diff / scale if scale > 0 else diff
        if count and rel > self.rel:
            self.rel, self.name = rel, name
        if show:
            fmt = lambda v: ("%.7g" % float(v[0])) if v.numel() == 1 else "[" + ", ".join("%.6g" % float(x) for x in v[:4]) + (", ...]" if v.numel() > 4 else "]")
            print("  %-44s twin %-40s golden %-40s rel %.2e" % (name, fmt(got), fmt(want), rel))
        return rel


def adam_check(opt, p, names, grads, ent, get, prefix):
    """One Adam step with the given gradients; the parameters against the fixture's
    <prefix>adam_after/* entries. Returns the Worst() of that comparison."""
    for n, g in zip(names, grads):
        p[n].grad = g
    with torch.no_grad():
        opt.step()
    aw = Worst()
    for n in ent:
        if n.startswith(prefix + "adam_after/"):
            aw.check(n[len(prefix):], p[n[len(prefix + "adam_after/"):]], get(n), show=False)
    return aw


def check_golden(d):
    man, ent, get = load_fixture(d)
    ro = man["resolved_options"]
    meta = {k: ro[k] for k in ("netE_num_downsampling_sp", "netE_num_downsampling_gl", "netG_num_base_resnet_layers")}
    p = {n[len("state_dict/"):]: get(n) for n in ent if n.startswith("state_dict/")}
    p = {n: v for n, v in p.items() if is_param(n) or n == "D.age_cluster"}
    noise = {m: get("noise/" + m) for m in man["generator_noise_modules"]}
    net = TrainNet(p, meta, noise)
    X, Y, L = get("batch/real"), get("batch/real_swap"), get("batch/label")
    g_names = [n for n in p if is_param(n) and n.split(".")[0] in ("E", "G", "TExp", "TAge")]
    d_names = [n for n in p if is_param(n) and n.startswith("D.")]
    w = Worst()

    print("generator step (%s, B = %d, fixed noise maps, train_G/random_age)" % (man["config"], X.shape[0]))
    set_grad(p, g_names, True), set_grad(p, d_names, False)
    terms, total = generator_losses(net, X, Y, L, get("train_G/random_age"))
    for n in man["train"]["G_losses"]:
        w.check("loss/" + n, terms[n], get("train_G/loss/" + n))
    w.check("total", total, get("train_G/total"))
    grads = torch.autograd.grad(total, [p[n] for n in g_names])
    gw = Worst()
    noise_rel = 0.0
    for n, g in zip(g_names, grads):
        key = "train_G/grad/" + n
        if key not in ent:
            continue
        if n.endswith("noise.weight"):
            # sum over 256^2 * B products that cancel ~1000-fold: the float32 reference is only good
            # to ~1e-6 * sum|g n|, so these scalars are shown but not counted in the worst
            noise_rel = max(noise_rel, gw.check("grad/" + n, g, get(key), count=False, show=False))
        else:
            gw.check("grad/" + n, g, get(key), show=False)
    print("  gradients: %d tensors of E, G, TExp, TAge; worst %s rel %.2e (noise strengths, not counted: worst rel %.2e)"
          % (len(g_names), gw.name, gw.rel, noise_rel))
    if gw.rel > w.rel:
        w.rel, w.name = gw.rel, gw.name
    # one Adam step from zero state (T_age is in the optimizer; the fixture lists no T_age entry)
    opt_g, opt_d = optimizers(p, g_names, d_names)
    aw = adam_check(opt_g, p, g_names, grads, ent, get, "train_G/")
    print("  Adam (G side): worst %s rel %.2e" % (aw.name, aw.rel))
    if aw.rel > w.rel:
        w.rel, w.name = aw.rel, aw.name

    # D step and R1 at the original weights
    _, _, get = load_fixture(d)
    p2 = {n[len("state_dict/"):]: get(n) for n in ent if n.startswith("state_dict/")}
    for n in p:
        p[n] = p2[n]
    net = TrainNet(p, meta, noise)
    print("discriminator step (train_D/random_age)")
    set_grad(p, g_names, False), set_grad(p, d_names, True)
    terms, total = discriminator_losses(net, X, Y, L, get("train_D/random_age"))
    for n in ("D_real", "D_rec", "D_mix", "D_mix_age", "D_mix_seg"):
        w.check("loss/" + n, terms[n], get("train_D/loss/" + n))
    w.check("total", total, get("train_D/total"))
    gd = torch.autograd.grad(total, [p[n] for n in d_names])
    dw = Worst()
    for n, g in zip(d_names, gd):
        dw.check("grad/" + n, g, get("train_D/grad/" + n), show=False)
    print("  gradients: %d D tensors; worst %s rel %.2e" % (len(d_names), dw.name, dw.rel))
    print("lazy R1 (exact, double backward)")
    r1 = r1_penalty(net, X, L)
    w.check("loss/D_R1", r1, get("train_D/loss/D_R1"))
    r1_total = 16.0 * r1.mean()
    w.check("r1_total", r1_total, get("train_D/r1_total"))
    w.check("D_total (= total + mean D_R1)", total + r1.mean(), get("train_D/loss/D_total"))
    # parameters that d(D)/dx does not depend on (the last bias) get no R1 gradient
    gr = torch.autograd.grad(r1_total, [p[n] for n in d_names], allow_unused=True)
    rw = Worst()
    for n, g in zip(d_names, gr):
        rw.check("grad_R1/" + n, torch.zeros_like(p[n]) if g is None else g, get("train_D/grad_R1/" + n), show=False)
    print("  R1 gradients: %d D tensors; worst %s rel %.2e" % (len(d_names), rw.name, rw.rel))
    _, opt_d = optimizers(p, g_names, d_names)
    aw2 = adam_check(opt_d, p, d_names, gd, ent, get, "train_D/")
    print("  Adam (D, lr 0.002*16/17, beta2 0.99^(16/17)): worst %s rel %.2e" % (aw2.name, aw2.rel))
    for x in (dw, rw, aw2):
        if x.rel > w.rel:
            w.rel, w.name = x.rel, x.name
    ok = w.rel <= 1e-3
    print("worst relative difference: %.3e (%s) -> %s" % (w.rel, w.name, "OK" if ok else "FAIL (> 1e-3)"))
    return 0 if ok else 1


# ---------------------------------------------------------------------------------------------
# bench

def random_batch(pairs):
    """Like bench/bench_train.cpp's random_batch: 2P maps, DF ~ clamp(N(-0.05, 0.04), -0.1, 0),
    displacement ~ N(0, 0.06); labels = key expression r % 20 + age 0.1 + 0.8 r / B."""
    B = 2 * pairs

    def img():
        return torch.cat([(torch.randn(B, 1, 256, 256) * 0.04 - 0.05).clamp(-0.1, 0.0),
                          torch.randn(B, 1, 256, 256) * 0.06], dim=1)
    rows = torch.from_numpy(exp_table())
    L = torch.cat([rows[torch.arange(B) % N_EXP], (0.1 + 0.8 * torch.arange(B, dtype=torch.float32) / B)[:, None]], 1)
    return img(), img(), L


def from_weights(o):
    """The net on --weights (noise: fresh N(0,1) per G call, seeded by --seed), its parameters, the
    file's metadata and the G-side / D parameter names."""
    meta, p = read_safetensors(o.weights)
    names = [n for n in p if is_param(n)]
    g_names = [n for n in names if n.split(".")[0] in ("E", "G", "TExp", "TAge")]
    d_names = [n for n in names if n.startswith("D.")]
    torch.manual_seed(o.seed)
    return TrainNet(p, meta, None), p, meta, g_names, d_names


def bench(o):
    net, p, meta, g_names, d_names = from_weights(o)
    X, Y, L = random_batch(o.pairs)
    B = X.shape[0]
    opt_g, opt_d = optimizers(p, g_names, d_names)

    def timed_step(opt, loss_fn):
        """zero_grad, loss, backward, Adam step; returns (loss, wall s, process CPU s)."""
        c, t = time.process_time(), time.perf_counter()
        opt.zero_grad(set_to_none=True)
        loss = loss_fn()
        loss.backward()
        opt.step()
        return loss, time.perf_counter() - t, time.process_time() - c

    # D step (§8.4)
    set_grad(p, g_names, False), set_grad(p, d_names, True)
    loss_d, d_s, d_c = timed_step(opt_d, lambda: discriminator_losses(net, X, Y, L, torch.rand(B, 1))[1])
    # lazy R1 step (§8.5): a second D Adam step on 16 * mean(R1)
    r1_s = r1_c = None
    if o.r1:
        _, r1_s, r1_c = timed_step(opt_d, lambda: 16.0 * r1_penalty(net, X, L).mean())
    # G step (§8.2-§8.3): E, G, T_exp, T_age; D frozen (gradients flow through it to the fakes)
    set_grad(p, g_names, True), set_grad(p, d_names, False)
    loss_g, g_s, g_c = timed_step(opt_g, lambda: generator_losses(net, X, Y, L, torch.rand(B, 1))[1])
    with torch.no_grad():
        _, _, logits, _ = net.discriminate(X, L)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / (1 << 20)  # KiB on Linux -> GiB
    print(json.dumps({"g_step_s": g_s, "d_step_s": d_s, "r1_step_s": r1_s,
                      "iteration_s": g_s + d_s + (r1_s / 16.0 if r1_s is not None else 0.0),
                      "peak_rss_gib": peak, "torch": torch.__version__, "threads": torch.get_num_threads(),
                      "pairs": o.pairs, "config": meta.get("config", "?"),
                      "g_step_cpu_s": g_c, "d_step_cpu_s": d_c, "r1_step_cpu_s": r1_c,
                      "flush_denormal": not o.keep_denormals, "loss_g": float(loss_g), "loss_d": float(loss_d),
                      "d_real_logit_absmax": float(logits.abs().max())}))
    return 0


def train(o):
    """Trains from --weights on the batches in --batches (raw float32, per batch: real (2P,2,256,256),
    real_swap (same), label (2P,30), as semm's dataset produced them): one D step (+ lazy R1 every
    16th) then one G step per iteration, each on the next batch, fresh noise and random ages; writes
    every G-step loss term per iteration to --csv."""
    net, p, _, g_names, d_names = from_weights(o)
    opt_g, opt_d = optimizers(p, g_names, d_names)
    B = 2 * o.pairs
    per = 2 * B * 2 * 256 * 256 + B * 30
    data = np.memmap(o.batches, dtype=np.float32, mode="r")
    if data.size < per * 2 * o.iters:
        raise SystemExit("%s: %d batches, %d iterations need %d" % (o.batches, data.size // per, o.iters, 2 * o.iters))

    def batch(k):
        a = np.array(data[k * per:(k + 1) * per])
        n = B * 2 * 256 * 256
        X = torch.from_numpy(a[:n].reshape(B, 2, 256, 256))
        Y = torch.from_numpy(a[n:2 * n].reshape(B, 2, 256, 256))
        return X, Y, torch.from_numpy(a[2 * n:].reshape(B, 30))

    out, keys, d_steps = open(o.csv, "w"), None, 0
    for it in range(o.iters):
        t0 = time.perf_counter()
        X, Y, L = batch(2 * it)
        set_grad(p, g_names, False), set_grad(p, d_names, True)
        opt_d.zero_grad(set_to_none=True)
        dt, dtot = discriminator_losses(net, X, Y, L, torch.rand(B, 1))
        dtot.backward()
        opt_d.step()
        d_steps += 1
        if d_steps % 16 == 0:
            opt_d.zero_grad(set_to_none=True)
            (16.0 * r1_penalty(net, X, L).mean()).backward()
            opt_d.step()
        X, Y, L = batch(2 * it + 1)
        set_grad(p, g_names, True), set_grad(p, d_names, False)
        opt_g.zero_grad(set_to_none=True)
        gt, gtot = generator_losses(net, X, Y, L, torch.rand(B, 1))
        gtot.backward()
        opt_g.step()
        row = {k: float(v.mean()) for k, v in gt.items()}
        row["total"], row["D_total"] = float(gtot), float(dtot)
        if keys is None:
            keys = sorted(row)
            out.write("iteration," + ",".join(keys) + "\n")
        out.write("%d," % it + ",".join("%.6g" % row[k] for k in keys) + "\n")
        out.flush()
        print("it %d  %.2f s  G %.4f  L1d %.4f  FM %.4f" % (it, time.perf_counter() - t0, row["total"],
                                                      row["G_L1_dpmap"], row["G_FM"]), file=sys.stderr)
    return 0


def main():
    a = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    a.add_argument("--weights")
    a.add_argument("--pairs", type=int, default=2)
    a.add_argument("--threads", type=int, default=2)
    a.add_argument("--seed", type=int, default=0)
    a.add_argument("--r1", action="store_true", help="also run and time the lazy-R1 step")
    a.add_argument("--check-golden", metavar="DIR")
    a.add_argument("--train-batches", dest="batches", metavar="FILE", help="train on these batches (see train())")
    a.add_argument("--iters", type=int, default=100)
    a.add_argument("--csv", default="twin_losses.csv")
    a.add_argument("--keep-denormals", action="store_true", help="do not flush denormal floats to zero")
    o = a.parse_args()
    torch.set_num_threads(o.threads)
    torch.set_flush_denormal(not o.keep_denormals)
    if o.check_golden:
        return check_golden(o.check_golden)
    if not o.weights:
        a.error("--weights or --check-golden is required")
    return train(o) if o.batches else bench(o)


if __name__ == "__main__":
    sys.exit(main())
