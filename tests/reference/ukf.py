#!/usr/bin/env python3
"""filterpy reference for src/eval/ukf.rs: UKF (Merwe scaled sigma points) + RTS smoother.

Writes tests/reference/ukf.json: a fixed noisy KBM trajectory (positions), the filter's
settings, and filterpy's filtered and smoothed means and covariances, which the Rust
implementation must reproduce to 1e-8 (tests/ukf.rs).

Run from the repository root:  pip install filterpy numpy && python3 tests/reference/ukf.py
The process model is one RK4 step of the kinematic bicycle model on [x, y, θ, v, κ, a]
with κ and a held, written exactly as src/kbm.rs (`rk4_step`).
"""
import json
import math

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

DT = 0.04
N_STEPS = 60


def f(x, y, th, v, k, a):
    return (v * math.cos(th), v * math.sin(th), v * k, a)


def rk4(s, dt):
    x, y, th, v, k, a = s
    k1 = f(x, y, th, v, k, a)
    k2 = f(x + dt / 2 * k1[0], y + dt / 2 * k1[1], th + dt / 2 * k1[2], v + dt / 2 * k1[3], k, a)
    k3 = f(x + dt / 2 * k2[0], y + dt / 2 * k2[1], th + dt / 2 * k2[2], v + dt / 2 * k2[3], k, a)
    k4 = f(x + dt * k3[0], y + dt * k3[1], th + dt * k3[2], v + dt * k3[3], k, a)
    return np.array([
        x + dt / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
        y + dt / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
        th + dt / 6.0 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
        v + dt / 6.0 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
        k,
        a,
    ])


def fx(s, dt):
    return rk4(s, dt)


def hx(s):
    return s[:2]


rng = np.random.default_rng(20261213)
truth = [np.array([0.0, 0.0, 0.3, 8.0, 0.02, 0.5])]
for i in range(N_STEPS - 1):
    s = rk4(truth[-1], DT)
    s[4] = 0.02 + 0.01 * math.sin(0.1 * i)
    s[5] = 0.5 * math.cos(0.07 * i)
    truth.append(s)
zs = np.array([t[:2] + rng.normal(0.0, 0.05, 2) for t in truth])

alpha, beta, kappa = 0.5, 2.0, -3.0
points = MerweScaledSigmaPoints(6, alpha=alpha, beta=beta, kappa=kappa)
ukf = UnscentedKalmanFilter(dim_x=6, dim_z=2, dt=DT, hx=hx, fx=fx, points=points)
x0 = np.array([zs[0][0], zs[0][1], 0.25, 7.5, 0.0, 0.0])
P0 = np.diag([0.1, 0.1, 0.2, 1.0, 1e-3, 0.5])
Q = np.diag([1e-4, 1e-4, 1e-4, 1e-3, 1e-5, 1e-2])
R = np.diag([0.05 ** 2, 0.05 ** 2])
ukf.x, ukf.P, ukf.Q, ukf.R = x0.copy(), P0.copy(), Q.copy(), R.copy()
xs, ps = ukf.batch_filter(zs)
sx, sp, _ = ukf.rts_smoother(xs, ps)

out = {
    "dt": DT, "alpha": alpha, "beta": beta, "kappa": kappa,
    "x0": x0.tolist(), "P0": P0.tolist(), "Q": Q.tolist(), "R": R.tolist(),
    "zs": zs.tolist(),
    "filtered_x": xs.tolist(), "filtered_P": ps.tolist(),
    "smoothed_x": sx.tolist(), "smoothed_P": sp.tolist(),
}
with open("tests/reference/ukf.json", "w") as fh:
    json.dump(out, fh, indent=1)
print("wrote tests/reference/ukf.json", len(zs), "steps")
