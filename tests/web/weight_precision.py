#!/usr/bin/env python3
"""What shrinking the browser build's model would cost (issue 8's size goal): decodes 500
draws of pita-phy's fitted latent Gaussian with its f16 weights, and again with the weights
rounded to fewer mantissa bits or to int8 (per output column), and prints the position error
against the f16 decode together with the weights' gzip size (plain, and with the f16 bytes
split into high and low planes). numpy only. Run from the repository root:

    python3 tests/web/weight_precision.py
"""
import json
import struct
import zlib

import numpy as np

T = 350
raw = open("models/pita-phy/model.safetensors", "rb").read()
(n,) = struct.unpack("<Q", raw[:8])
header, body = json.loads(raw[8 : 8 + n]), raw[8 + n :]
W = {}
for k, v in header.items():
    if k != "__metadata__":
        a, b = v["data_offsets"]
        W[k] = np.frombuffer(body[a:b], dtype=np.float16).reshape(v["shape"])

lat = json.load(open("models/pita-phy/latent.json"))
mean, comps, sigma = np.array(lat["mean"]), np.array(lat["components"]), np.array(lat["sigma"])
Z = mean + (np.random.default_rng(0).standard_normal((500, len(sigma))) * sigma) @ comps


def decode(w):
    x = Z.astype(np.float32)
    for i in range(12):
        x = x @ w[f"decoder.layers.{i}.weight"].astype(np.float32) + w[f"decoder.layers.{i}.bias"].astype(np.float32)
        if i < 11:
            x = np.maximum(x, 0)
    return np.stack([x[:, :T] * 50, x[:, T : 2 * T] * 50], -1)  # metres (pita: x, y blocks first)


def round_mantissa(a, keep):
    drop = 10 - keep
    u = a.view(np.uint16).astype(np.uint32)
    u = ((u + ((1 << (drop - 1)) if drop else 0)) >> drop) << drop
    return u.astype(np.uint16).view(np.float16)


def int8_columns(a):
    f = a.astype(np.float32)
    s = np.abs(f).max(0) / 127
    return (np.round(f / s).clip(-127, 127) * s).astype(np.float16)


def report(label, w, stored=None):
    err = np.linalg.norm(decode(w) - P0, axis=-1)
    if stored is None:
        b = np.frombuffer(b"".join(w[k].tobytes() for k in sorted(w)), dtype=np.uint8)
        gz = len(zlib.compress(b.tobytes(), 6)) / 1e6
        split = (len(zlib.compress(b[1::2].tobytes(), 6)) + len(zlib.compress(b[0::2].tobytes(), 6))) / 1e6
        size = f"weights gzip {gz:.1f} MB, byte-planes gzip {split:.1f} MB"
    else:
        size = f"weights gzip {len(zlib.compress(stored, 6)) / 1e6:.1f} MB (int8 + f16 biases and scales)"
    print(f"{label:>22}: position error mean {100 * err.mean():5.2f} cm, p99 {100 * np.percentile(err, 99):5.2f} cm, "
          f"max {100 * err.max():5.2f} cm; {size}")


P0 = decode(W)
for keep in (10, 8, 7, 6, 5):
    report(f"f16, {keep} mantissa bits", {k: round_mantissa(v, keep) if k.endswith("weight") else v for k, v in W.items()})
stored = b"".join(
    (np.round(v.astype(np.float32) / (np.abs(v.astype(np.float32)).max(0) / 127)).astype(np.int8).tobytes()
     + (np.abs(v.astype(np.float32)).max(0) / 127).astype(np.float16).tobytes())
    if k.endswith("weight") else v.tobytes()
    for k, v in sorted(W.items()))
report("int8 per column", {k: int8_columns(v) if k.endswith("weight") else v for k, v in W.items()}, stored)
