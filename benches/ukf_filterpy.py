#!/usr/bin/env python3
"""filterpy side of benches/ukf.rs: the same UKF + RTS smoother on tests/reference/ukf.json.
Run from the repository root:  pip install filterpy numpy && python3 benches/ukf_filterpy.py
"""
import json
import time

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

src = open("tests/reference/ukf.py").read()
ns = {}
exec(src.split("rng = np.random")[0], ns)  # fx, hx exactly as the fixture script
r = json.load(open("tests/reference/ukf.json"))
zs = np.array(r["zs"])


def run():
    pts = MerweScaledSigmaPoints(6, alpha=r["alpha"], beta=r["beta"], kappa=r["kappa"])
    u = UnscentedKalmanFilter(dim_x=6, dim_z=2, dt=r["dt"], hx=ns["hx"], fx=ns["fx"], points=pts)
    u.x, u.P, u.Q, u.R = np.array(r["x0"]), np.array(r["P0"]), np.array(r["Q"]), np.array(r["R"])
    xs, ps = u.batch_filter(zs)
    return u.rts_smoother(xs, ps)


run()
n = 30
t0 = time.perf_counter()
for _ in range(n):
    run()
print(f"filterpy: {(time.perf_counter() - t0) / n * 1e3:.3f} ms per 60-step filter + smoother")
