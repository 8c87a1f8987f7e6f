#!/usr/bin/env python3
"""PyTorch CPU baseline for `pita bench`: the same networks, losses and optimiser.

Measures training samples/s (forward, loss, backward, AdamW step on one batch) of the
paper-size autoencoders and the one-sample decode latency, on the CPU threads given.
Architecture, layouts and scales are those of src/model/config.rs and src/model/loss.rs:
ReLU MLP 700 → 768,768,640,640,576,576,512,512,448,448,384 → 320 and mirrored,
AdamW(lr 1e-4, eps 1e-8, weight decay 1e-4), batch 256, float32.

The action-space model is measured twice: `action` integrates the KBM by RK4 in a loop of
T steps (how the paper's model is usually written), `action-prefix` with the prefix-sum
form that src/model/loss.rs uses (identical numbers, far fewer autograd nodes).

Run:  python3 benches/train_torch.py [--threads 2] [--steps 10] [--json out.json]
Needs: pip install torch numpy
"""
import argparse
import json
import math
import time

import numpy as np
import torch

T, DT = 350, 0.04
POS, HEAD, SPEED, CURV, ACC = 50.0, 1.0, 10.0, 0.1, 2.0
WIDTHS = [768, 768, 640, 640, 576, 576, 512, 512, 448, 448, 384]
LATENT = 320
LAMBDA1, LAMBDA2 = 1.976e-4, 1.028e-2
OUT = {"ae": 2 * T, "action": 2 * T + 4, "action-prefix": 2 * T + 4, "pita-rec": 6 * T}


def mlp(dims):
    layers = []
    for i, (a, b) in enumerate(zip(dims[:-1], dims[1:])):
        layers.append(torch.nn.Linear(a, b))
        if i + 2 < len(dims):
            layers.append(torch.nn.ReLU())
    return torch.nn.Sequential(*layers)


class AE(torch.nn.Module):
    def __init__(self, variant):
        super().__init__()
        self.enc = mlp([2 * T] + WIDTHS + [LATENT])
        self.dec = mlp([LATENT] + WIDTHS[::-1] + [OUT[variant]])

    def forward(self, x):
        return self.dec(self.enc(x))


def grad_t(a):
    first = (a[:, 1:2] - a[:, 0:1]) / DT
    last = (a[:, -1:] - a[:, -2:-1]) / DT
    mid = (a[:, 2:] - a[:, :-2]) / (2 * DT)
    return torch.cat([first, mid, last], 1)


def rk4_loop(x, y, th, v, k, a):
    xs, ys, ths, vs = [x], [y], [th], [v]
    h = DT
    for t in range(T - 1):
        kk, ak = k[:, t:t + 1], a[:, t:t + 1]
        v2 = v + h / 2 * ak
        v4 = v + h * ak
        th2 = th + h / 2 * v * kk
        th3 = th + h / 2 * v2 * kk
        th4 = th + h * v2 * kk
        x = x + h / 6 * (v * torch.cos(th) + 2 * v2 * torch.cos(th2) + 2 * v2 * torch.cos(th3) + v4 * torch.cos(th4))
        y = y + h / 6 * (v * torch.sin(th) + 2 * v2 * torch.sin(th2) + 2 * v2 * torch.sin(th3) + v4 * torch.sin(th4))
        th = th + h / 6 * (v + 4 * v2 + v4) * kk
        v = v + h * ak
        xs.append(x); ys.append(y); ths.append(th); vs.append(v)
    return torch.cat(xs, 1), torch.cat(ys, 1), torch.cat(ths, 1), torch.cat(vs, 1)


def rk4_prefix(x0, y0, th0, v0, k, a):
    h = DT
    kk, ak = k[:, :-1], a[:, :-1]
    v = torch.cumsum(torch.cat([v0, h * ak], 1), 1)
    vk = v[:, :-1]
    v2, v4 = vk + h / 2 * ak, vk + h * ak
    th = torch.cumsum(torch.cat([th0, h * v2 * kk], 1), 1)
    thk = th[:, :-1]
    th2, th3, th4 = thk + h / 2 * vk * kk, thk + h / 2 * v2 * kk, thk + h * v2 * kk
    dx = vk * torch.cos(thk) + 2 * v2 * torch.cos(th2) + 2 * v2 * torch.cos(th3) + v4 * torch.cos(th4)
    dy = vk * torch.sin(thk) + 2 * v2 * torch.sin(th2) + 2 * v2 * torch.sin(th3) + v4 * torch.sin(th4)
    x = torch.cumsum(torch.cat([x0, h / 6 * dx], 1), 1)
    y = torch.cumsum(torch.cat([y0, h / 6 * dy], 1), 1)
    return x, y, th, v


def decode(variant, out):
    if variant == "ae":
        return out[:, :T] * POS, out[:, T:] * POS, None
    if variant.startswith("action"):
        s0 = (out[:, 0:1] * POS, out[:, 1:2] * POS, out[:, 2:3] * HEAD, out[:, 3:4] * SPEED)
        k, a = out[:, 4:4 + T] * CURV, out[:, 4 + T:] * ACC
        roll = rk4_loop if variant == "action" else rk4_prefix
        x, y, th, v = roll(*s0, k, a)
        return x, y, (x, y, th, v, k, a)
    blocks = [out[:, i * T:(i + 1) * T] * s for i, s in enumerate([POS, POS, HEAD, SPEED, CURV, ACC])]
    return blocks[0], blocks[1], tuple(blocks)


def loss_fn(variant, out, inp):
    x, y, tr = decode(variant, out)
    rec = ((x - inp[:, :T] * POS) ** 2 + (y - inp[:, T:] * POS) ** 2).sum(1).mean()
    if variant != "pita-rec":
        return rec
    x, y, th, v, k, a = tr
    terms = [
        ((grad_t(x) - v * torch.cos(th)) ** 2).sum(1).mean(),
        ((grad_t(y) - v * torch.sin(th)) ** 2).sum(1).mean(),
        ((grad_t(th) - v * k) ** 2).sum(1).mean(),
        ((grad_t(v) - a) ** 2).sum(1).mean(),
        (k ** 2).sum(1).mean(),
        (a ** 2).sum(1).mean(),
    ]
    return LAMBDA1 * rec + 0.5 * LAMBDA2 * sum(terms)


def synthetic_rows(n, seed):
    rng = np.random.default_rng(seed)
    rows = np.zeros((n, 2 * T), dtype=np.float32)
    for i in range(n):
        v, k = rng.uniform(2, 14), rng.uniform(-0.05, 0.05)
        x = y = th = 0.0
        for t in range(T):
            rows[i, t], rows[i, T + t] = x / POS, y / POS
            x += v * math.cos(th) * DT
            y += v * math.sin(th) * DT
            th += v * k * DT
    return torch.from_numpy(rows)


def train_throughput(variant, batch, warmup, steps):
    torch.manual_seed(1)
    net = AE(variant)
    opt = torch.optim.AdamW(net.parameters(), lr=1e-4, eps=1e-8, weight_decay=1e-4)
    inp = synthetic_rows(batch, 1)

    def run(n):
        for _ in range(n):
            opt.zero_grad(set_to_none=True)
            l = loss_fn(variant, net(inp), inp)
            l.item()
            l.backward()
            opt.step()

    run(warmup)
    t0 = time.perf_counter()
    run(steps)
    s = time.perf_counter() - t0
    return batch * steps / s


def decode_latency_ms(variant, repeats):
    torch.manual_seed(2)
    net = AE(variant).eval()
    z = torch.sin(torch.arange(LATENT, dtype=torch.float32) * 0.1)[None, :]
    times = []
    with torch.inference_mode():
        for i in range(repeats + 5):
            t0 = time.perf_counter()
            out = net.dec(z)
            x, y, tr = decode(variant, out)
            x.numpy(); y.numpy()
            if tr is not None:
                [t.numpy() for t in tr]
            if i >= 5:
                times.append((time.perf_counter() - t0) * 1e3)
    return float(np.median(times))


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--batch", type=int, default=256)
    p.add_argument("--steps", type=int, default=10)
    p.add_argument("--decodes", type=int, default=200)
    p.add_argument("--variants", default="ae,action,action-prefix,pita-rec")
    p.add_argument("--json")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    rows = []
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads")
    print("variant         batch  train samples/s  decode 1 sample (median ms)")
    for v in args.variants.split(","):
        sps = train_throughput(v, args.batch, 2, args.steps)
        ms = decode_latency_ms(v, args.decodes)
        print(f"{v:<15} {args.batch:>5}  {sps:>15.0f}  {ms:>10.3f}", flush=True)
        rows.append({"variant": v, "batch": args.batch, "steps": args.steps,
                     "samples_per_s": sps, "decode_ms": ms})
    if args.json:
        with open(args.json + ".tmp", "w") as f:
            json.dump({"torch": torch.__version__, "threads": args.threads, "rows": rows}, f, indent=2)
        import os
        os.replace(args.json + ".tmp", args.json)


if __name__ == "__main__":
    main()
