#!/usr/bin/env python3
"""Independent float64 reference for the autoencoders' losses (numpy only).

Writes tests/reference/golden.json: a small fixed input and output batch, and the values
the Rust code must reproduce to 1e-5 relative (tests/golden.rs): L_rec, the six L_phy
terms, the PITA total, α(τ), and one RK4 rollout of the action-space decoding.

Run from the repository root:  python3 tests/reference/golden.py
Layouts and scales are those of src/model/loss.rs and src/model/config.rs.
"""
import json
import math

import numpy as np

T = 8
B = 2
DT = 0.04
POS, HEAD, SPEED, CURV, ACC = 50.0, 1.0, 10.0, 0.1, 2.0
W = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
LAMBDA1, LAMBDA2, GAMMA, M = 1.976e-4, 1.028e-2, 0.595, 5.0
STEP, MAX_STEPS = 100, 1000

rng = np.random.default_rng(20241213)
# Values are rounded to f32 so that both sides start from the same numbers.
inp = rng.uniform(-0.5, 0.5, size=(B, 2 * T)).astype(np.float32).astype(np.float64)
pita_out = rng.uniform(-0.5, 0.5, size=(B, 6 * T)).astype(np.float32).astype(np.float64)
pita_out[:, 3 * T:4 * T] += 0.8  # positive speeds
act_out = rng.uniform(-0.5, 0.5, size=(B, 2 * T + 4)).astype(np.float32).astype(np.float64)
act_out[:, 3] += 0.8


def alpha(step, max_steps, gamma, m):
    return min(1.0, math.exp(m * (step / (gamma * max_steps) - 1.0)))


def grad(a):
    return np.gradient(a, DT, axis=1)


x_in, y_in = inp[:, :T] * POS, inp[:, T:] * POS
x, y = pita_out[:, :T] * POS, pita_out[:, T:2 * T] * POS
th, v = pita_out[:, 2 * T:3 * T] * HEAD, pita_out[:, 3 * T:4 * T] * SPEED
k, a = pita_out[:, 4 * T:5 * T] * CURV, pita_out[:, 5 * T:] * ACC
rec = np.mean(np.sum((x - x_in) ** 2 + (y - y_in) ** 2, axis=1))
terms = [
    np.mean(np.sum((grad(x) - v * np.cos(th)) ** 2, axis=1)),
    np.mean(np.sum((grad(y) - v * np.sin(th)) ** 2, axis=1)),
    np.mean(np.sum((grad(th) - v * k) ** 2, axis=1)),
    np.mean(np.sum((grad(v) - a) ** 2, axis=1)),
    np.mean(np.sum(k ** 2, axis=1)),
    np.mean(np.sum(a ** 2, axis=1)),
]
al = alpha(STEP, MAX_STEPS, GAMMA, M)
total = LAMBDA1 * rec + al * LAMBDA2 * sum(w * t for w, t in zip(W, terms))


def stag(q, f):
    """Forward difference between steps against the mean of f at both ends."""
    return (q[:, 1:] - q[:, :-1]) / DT - 0.5 * (f[:, 1:] + f[:, :-1])


terms_staggered = [
    np.mean(np.sum(stag(x, v * np.cos(th)) ** 2, axis=1)),
    np.mean(np.sum(stag(y, v * np.sin(th)) ** 2, axis=1)),
    np.mean(np.sum(stag(th, v * k) ** 2, axis=1)),
    np.mean(np.sum(stag(v, a) ** 2, axis=1)),
    terms[4],
    terms[5],
]
total_staggered = LAMBDA1 * rec + al * LAMBDA2 * sum(w * t for w, t in zip(W, terms_staggered))

# The spline output head: uniform cubic B-splines, knots every H steps, centred at -H, 0, H, ...
SPLINE_T, SPLINE_H = 23, 5
SPLINE_K = math.ceil((SPLINE_T - 1) / SPLINE_H) + 3
u = np.abs((np.arange(SPLINE_T)[None, :] - (np.arange(SPLINE_K)[:, None] - 1) * SPLINE_H) / SPLINE_H)
basis = np.where(u < 1, 2 / 3 - u ** 2 + u ** 3 / 2, np.where(u < 2, (2 - u) ** 3 / 6, 0.0))
spline_coef = rng.uniform(-1, 1, size=SPLINE_K).astype(np.float32).astype(np.float64)
spline_values = spline_coef @ basis


def f(s, kap, acc):
    return np.array([s[3] * math.cos(s[2]), s[3] * math.sin(s[2]), s[3] * kap, acc])


rollout = []
for b in range(B):
    s = np.array([act_out[b, 0] * POS, act_out[b, 1] * POS, act_out[b, 2] * HEAD, act_out[b, 3] * SPEED])
    kap = act_out[b, 4:4 + T] * CURV
    acc = act_out[b, 4 + T:] * ACC
    states = [s.copy()]
    for t in range(T - 1):
        k1 = f(s, kap[t], acc[t])
        k2 = f(s + DT / 2 * k1, kap[t], acc[t])
        k3 = f(s + DT / 2 * k2, kap[t], acc[t])
        k4 = f(s + DT * k3, kap[t], acc[t])
        s = s + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        states.append(s.copy())
    rollout.append(np.array(states).T.tolist())  # [4][T]

out = {
    "t": T, "dt": DT, "w": W, "step": STEP, "max_steps": MAX_STEPS,
    "input": inp.tolist(), "pita_out": pita_out.tolist(), "action_out": act_out.tolist(),
    "alpha": al, "rec": rec, "terms": terms, "total": total, "rollout": rollout,
    "terms_staggered": terms_staggered, "total_staggered": total_staggered,
    "spline": {"t": SPLINE_T, "h": SPLINE_H, "coefficients": spline_coef.tolist(),
               "values": spline_values.tolist()},
    "generator": "tests/reference/golden.py (numpy %s)" % np.__version__,
}
with open("tests/reference/golden.json", "w") as fh:
    json.dump(out, fh, indent=1)
print("wrote tests/reference/golden.json: rec %.6g, total %.6g, alpha %.6g" % (rec, total, al))
