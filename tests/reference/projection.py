#!/usr/bin/env python3
"""Independent reference solver for the KBM projection (numpy + scipy).

Finds the exact kinematic-bicycle trajectory closest to given positions.

State per frame z_k = (x, y, θ, v, κ, a), k = 0..T-1; decision variables: the initial
state z_0 (6 numbers) and the inputs w_k = (q_k, j_k), k = 0..T-2 (curvature rate, jerk).
Dynamics: (x, y, θ, v)_{k+1} = one classical RK4 step (h = dt) of
f(s, u) = (v cos θ, v sin θ, v κ, a) with u = (κ_k, a_k) held over the step;
κ_{k+1} = κ_k + dt q_k;  a_{k+1} = a_k + dt j_k.
Cost (minimised):
  J = Σ_k [(x_k − px_k)² + (y_k − py_k)² + w_v max(0, v_floor − v_k)²]
    + Σ_{k<T-1} [w_q q_k² + w_j j_k²] + Σ_i prior_i (z_0,i − ref_i)²

Solved with scipy.optimize.least_squares (method 'trf', exact trust-region solves,
ftol = xtol = gtol = 1e-15) on the sqrt-weighted residual vector, with an analytic
Jacobian built from forward sensitivities of the rollout (per-step 6×6 state and 6×2
input Jacobians of the RK4 step, accumulated as a dense (T, 6, nvar) array). Because a
trust region crawls at the kink of max(0, v_floor − v) (w_v = 1e6), least_squares is
started from a pre-solve: Levenberg-Marquardt on the normal equations, then primal
active-set rounds on the speed floor (LM with the set of frames below v_floor frozen,
re-derived until it no longer changes), then LM on the exact cost. "nfev", "status",
"optimality" in the output are those of the final least_squares call.
Three starts, each a central-difference inversion (v, θ from numpy.gradient, θ unwrapped
and held where speed < 0.1 m/s, κ = θ'/v clipped to ±0.5, a = v' clipped to ±10; inputs
by forward differences of κ, a) of: the raw positions, Savitzky-Golay (cubic) smoothed
positions over 21 frames, and over 51 frames. Every start whose pre-solved cost is within
1 % of the best is polished by least_squares; the lowest cost is kept.

CLI (from the repository root):
  python3 tests/reference/projection.py INPUT.json OUTPUT.json
  python3 tests/reference/projection.py --make-synthetic OUT.json
  python3 tests/reference/projection.py --selftest
Requires numpy and scipy (pip install numpy scipy).

INPUT:  {"dt", "settings": {"w_q", "w_j", "w_v", "v_floor", "prior": [6]},
         "cases": [{"name", "xy": [[x, y], ...], "ref": [6]}]}
OUTPUT: {"dt", "settings", "cases": [{"name", "cost", "z0": [6], "w": [[q, j], ...],
         "states": [[x, y, θ, v, κ, a], ...], "nfev", "status", "optimality"}]}
"""
import json
import math
import os
import sys
import time

# Single-threaded BLAS by default: the matrices are small (~1750 x 700) and threaded BLAS
# thrashes badly on a loaded machine. Override by setting the variables beforehand.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402
from scipy.linalg import cho_factor, cho_solve  # noqa: E402
from scipy.optimize import least_squares  # noqa: E402
from scipy.signal import savgol_filter  # noqa: E402


# ---------------------------------------------------------------------------------------
# Dynamics
# ---------------------------------------------------------------------------------------

def rk4_step(x, y, th, v, k, a, h):
    """One classical RK4 step of the KBM with κ, a held. Plain scalar floats."""
    c, s = math.cos(th), math.sin(th)
    k1 = (v * c, v * s, v * k, a)
    th2, v2 = th + h / 2 * k1[2], v + h / 2 * k1[3]
    c, s = math.cos(th2), math.sin(th2)
    k2 = (v2 * c, v2 * s, v2 * k, a)
    th3, v3 = th + h / 2 * k2[2], v + h / 2 * k2[3]
    c, s = math.cos(th3), math.sin(th3)
    k3 = (v3 * c, v3 * s, v3 * k, a)
    th4, v4 = th + h * k3[2], v + h * k3[3]
    c, s = math.cos(th4), math.sin(th4)
    k4 = (v4 * c, v4 * s, v4 * k, a)
    h6 = h / 6.0
    return (
        x + h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
        y + h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
        th + h6 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
        v + h6 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
    )


def rollout(z0, w, dt):
    """Exact rollout: states (T, 6) from z0 (6,) and inputs w (T-1, 2)."""
    T = len(w) + 1
    out = np.empty((T, 6))
    x, y, th, v, k, a = (float(t) for t in z0)
    out[0] = (x, y, th, v, k, a)
    for i in range(T - 1):
        x, y, th, v = rk4_step(x, y, th, v, k, a, dt)
        k = k + dt * float(w[i][0])
        a = a + dt * float(w[i][1])
        out[i + 1] = (x, y, th, v, k, a)
    return out


def rollout_plain(z0, w, dt):
    """Second, independently written rollout (numpy vectors), used only for verification."""
    def f(s, u):
        return np.array([s[3] * np.cos(s[2]), s[3] * np.sin(s[2]), s[3] * u[0], u[1]])

    z = np.array(z0, dtype=float)
    out = [z.copy()]
    for q, j in w:
        s, u = z[:4], z[4:]
        k1 = f(s, u)
        k2 = f(s + dt / 2 * k1, u)
        k3 = f(s + dt / 2 * k2, u)
        k4 = f(s + dt * k3, u)
        z = np.concatenate([s + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4),
                            [u[0] + dt * q, u[1] + dt * j]])
        out.append(z.copy())
    return np.array(out)


def _jf(s, u):
    """Batched Jacobian of f w.r.t. p = (x, y, θ, v, κ, a): shape (N, 4, 6)."""
    th, v = s[:, 2], s[:, 3]
    c, sn = np.cos(th), np.sin(th)
    J = np.zeros((len(s), 4, 6))
    J[:, 0, 2] = -v * sn
    J[:, 0, 3] = c
    J[:, 1, 2] = v * c
    J[:, 1, 3] = sn
    J[:, 2, 3] = u[:, 0]
    J[:, 2, 4] = v
    J[:, 3, 5] = 1.0
    return J


def _f(s, u):
    th, v = s[:, 2], s[:, 3]
    return np.stack([v * np.cos(th), v * np.sin(th), v * u[:, 0], u[:, 1]], axis=1)


def step_jacobians(states, dt):
    """A_k = ∂z_{k+1}/∂z_k (N, 6, 6) and B_k = ∂z_{k+1}/∂w_k (N, 6, 2), k = 0..T-2,
    differentiating through the RK4 stages (batched over k)."""
    s = states[:-1, :4]
    u = states[:-1, 4:]
    N = len(s)
    h = dt
    eye6 = np.broadcast_to(np.eye(6), (N, 6, 6))
    # stage 1
    k1 = _f(s, u)
    dk1 = _jf(s, u)  # (N, 4, 6), since d(s1, u)/dp = I
    # stage 2
    s2 = s + h / 2 * k1
    P2 = eye6.copy()
    P2[:, :4, :] += h / 2 * dk1
    k2 = _f(s2, u)
    dk2 = _jf(s2, u) @ P2
    # stage 3
    s3 = s + h / 2 * k2
    P3 = eye6.copy()
    P3[:, :4, :] += h / 2 * dk2
    k3 = _f(s3, u)
    dk3 = _jf(s3, u) @ P3
    # stage 4
    s4 = s + h * k3
    P4 = eye6.copy()
    P4[:, :4, :] += h * dk3
    dk4 = _jf(s4, u) @ P4
    A = eye6.copy()
    A[:, :4, :] += h / 6.0 * (dk1 + 2.0 * dk2 + 2.0 * dk3 + dk4)
    B = np.zeros((N, 6, 2))
    B[:, 4, 0] = dt
    B[:, 5, 1] = dt
    return A, B


def sensitivities(states, dt):
    """S[k] = ∂z_k/∂(z0, w_0, ..., w_{T-2}): dense (T, 6, 6 + 2(T-1))."""
    T = len(states)
    nvar = 6 + 2 * (T - 1)
    A, B = step_jacobians(states, dt)
    S = np.zeros((T, 6, nvar))
    S[0, :, :6] = np.eye(6)
    for k in range(T - 1):
        m = 6 + 2 * k
        S[k + 1, :, :m] = A[k] @ S[k, :, :m]
        S[k + 1, :, m:m + 2] = B[k]
    return S


# ---------------------------------------------------------------------------------------
# Problem
# ---------------------------------------------------------------------------------------

class Problem:
    def __init__(self, xy, ref, dt, settings):
        self.xy = np.asarray(xy, dtype=float)
        self.T = len(self.xy)
        self.ref = np.asarray(ref, dtype=float)
        self.dt = float(dt)
        self.w_q = float(settings["w_q"])
        self.w_j = float(settings["w_j"])
        self.w_v = float(settings["w_v"])
        self.v_floor = float(settings["v_floor"])
        self.prior = np.asarray(settings["prior"], dtype=float)
        self.nvar = 6 + 2 * (self.T - 1)
        self.nres = 3 * self.T + 2 * (self.T - 1) + 6
        self._cache_p = None
        self._cache_states = None

    def split(self, p):
        return p[:6], p[6:].reshape(self.T - 1, 2)

    def states(self, p):
        if self._cache_p is None or not np.array_equal(p, self._cache_p):
            z0, w = self.split(p)
            self._cache_states = rollout(z0, w, self.dt)
            self._cache_p = np.array(p, copy=True)
        return self._cache_states

    def residuals(self, p, mask=None):
        """Residual vector; with `mask` (bool per frame) the speed-floor rows are the
        plain sqrt(w_v)·(v_floor − v_k) on the masked frames (fixed active set)."""
        T = self.T
        z = self.states(p)
        _, w = self.split(p)
        r = np.empty(self.nres)
        r[0:T] = z[:, 0] - self.xy[:, 0]
        r[T:2 * T] = z[:, 1] - self.xy[:, 1]
        if mask is None:
            r[2 * T:3 * T] = math.sqrt(self.w_v) * np.maximum(0.0, self.v_floor - z[:, 3])
        else:
            r[2 * T:3 * T] = math.sqrt(self.w_v) * (self.v_floor - z[:, 3]) * mask
        o = 3 * T
        r[o:o + T - 1] = math.sqrt(self.w_q) * w[:, 0]
        r[o + T - 1:o + 2 * (T - 1)] = math.sqrt(self.w_j) * w[:, 1]
        o += 2 * (T - 1)
        r[o:o + 6] = np.sqrt(self.prior) * (p[:6] - self.ref)
        return r

    def jacobian(self, p, mask=None):
        T = self.T
        z = self.states(p)
        S = sensitivities(z, self.dt)
        Jm = np.zeros((self.nres, self.nvar))
        Jm[0:T] = S[:, 0, :]
        Jm[T:2 * T] = S[:, 1, :]
        active = (self.v_floor - z[:, 3]) > 0.0 if mask is None else mask
        Jm[2 * T:3 * T] = -math.sqrt(self.w_v) * S[:, 3, :] * active[:, None]
        o = 3 * T
        idx = np.arange(T - 1)
        Jm[o + idx, 6 + 2 * idx] = math.sqrt(self.w_q)
        Jm[o + T - 1 + idx, 7 + 2 * idx] = math.sqrt(self.w_j)
        o += 2 * (T - 1)
        Jm[o + np.arange(6), np.arange(6)] = np.sqrt(self.prior)
        return Jm

    def cost_direct(self, z0, w, states):
        """J evaluated straight from the formula (independent of the residual vector)."""
        z = np.asarray(states)
        w = np.asarray(w)
        z0 = np.asarray(z0)
        J = np.sum((z[:, 0] - self.xy[:, 0]) ** 2 + (z[:, 1] - self.xy[:, 1]) ** 2
                   + self.w_v * np.maximum(0.0, self.v_floor - z[:, 3]) ** 2)
        J += np.sum(self.w_q * w[:, 0] ** 2 + self.w_j * w[:, 1] ** 2)
        J += np.sum(self.prior * (z0 - self.ref) ** 2)
        return float(J)


# ---------------------------------------------------------------------------------------
# Initial guess: central-difference inversion
# ---------------------------------------------------------------------------------------

def invert(xy, dt):
    """Central-difference inversion of positions into states (T, 6)."""
    xy = np.asarray(xy, dtype=float)
    x, y = xy[:, 0], xy[:, 1]
    vx = np.gradient(x, dt)
    vy = np.gradient(y, dt)
    v = np.hypot(vx, vy)
    raw = np.arctan2(vy, vx)
    valid = v >= 0.1
    th = np.zeros_like(raw)
    if valid.any():
        first = int(np.argmax(valid))
        th[:first + 1] = raw[first]
        for k in range(first + 1, len(raw)):
            th[k] = raw[k] if valid[k] else th[k - 1]
        th = np.unwrap(th)
    kappa = np.where(valid, np.gradient(th, dt) / np.maximum(v, 0.1), 0.0)
    kappa = np.clip(kappa, -0.5, 0.5)
    a = np.clip(np.gradient(v, dt), -10.0, 10.0)
    return np.stack([x, y, th, v, kappa, a], axis=1)


def guess_from(xy, dt):
    z = invert(xy, dt)
    q = np.diff(z[:, 4]) / dt
    j = np.diff(z[:, 5]) / dt
    return np.concatenate([z[0], np.stack([q, j], axis=1).ravel()])


def smooth(xy, window):
    """Savitzky-Golay (cubic) smoothing of the positions, `window` frames."""
    xy = np.asarray(xy, dtype=float)
    T = len(xy)
    win = min(window, T if T % 2 == 1 else T - 1)
    if win < 5:
        return xy.copy()
    return savgol_filter(xy, win, 3, axis=0, mode="interp")


# ---------------------------------------------------------------------------------------
# Solve
# ---------------------------------------------------------------------------------------

def lm_normal(prob, p, mask=None, max_iter=400, rtol=1e-15, stall=None):
    """Levenberg-Marquardt pre-solver on the normal equations (Marquardt column scaling,
    Nielsen damping update). Cheap per iteration (Cholesky of the nvar×nvar Gauss-Newton
    matrix instead of the SVD of the full Jacobian), used to get close to the optimum
    before least_squares polishes. With `stall`, stops once five iterations together
    reduce the cost by less than stall·cost. Returns (p, iterations, function evaluations)."""
    r = prob.residuals(p, mask)
    F = float(r @ r)
    lam, nu = 1e-4, 2.0
    nfev, small = 1, 0
    hist = [F]
    n = prob.nvar
    it = 0
    for it in range(1, max_iter + 1):
        J = prob.jacobian(p, mask)
        g = J.T @ r
        H = J.T @ J
        d = np.sqrt(np.diag(H))
        d[d == 0.0] = 1.0
        Hs = H / np.outer(d, d)
        gs = g / d
        if np.max(np.abs(gs)) <= 1e-15 * max(1.0, math.sqrt(F)):
            break
        accepted = False
        while lam < 1e20:
            try:
                c = cho_factor(Hs + lam * np.eye(n))
            except np.linalg.LinAlgError:
                lam *= 10.0
                continue
            step = -cho_solve(c, gs) / d
            pn = p + step
            rn = prob.residuals(pn, mask)
            nfev += 1
            Fn = float(rn @ rn)
            pred = -(2.0 * step @ g + step @ H @ step)
            rho = (F - Fn) / pred if pred > 0.0 else -1.0
            if rho > 0.0 and Fn <= F:
                dec = F - Fn
                p, r, F = pn, rn, Fn
                lam *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
                nu = 2.0
                accepted = True
                break
            lam *= nu
            nu *= 2.0
        if not accepted:
            break
        small = small + 1 if dec <= rtol * F else 0
        if small >= 3:
            break
        hist.append(F)
        if stall is not None and len(hist) > 5 and hist[-6] - F < stall * F:
            break
    return p, it, nfev


def presolve(prob, p0, verbose=True):
    """Phase 1: LM on the exact cost. Phase 2: primal active-set iterations on the speed
    floor (LM with the active set of max(0, v_floor − v) frozen, then re-derived), which
    avoids the trust-region crawl at the kink of the penalty. Keeps the lower exact cost."""
    def exact(p):
        r = prob.residuals(p)
        return float(r @ r)

    p1, it1, nf1 = lm_normal(prob, p0, max_iter=200, stall=1e-3)
    best_p, best_J = p1, exact(p1)
    p = p1
    it2 = nf2 = outer = 0
    for outer in range(1, 41):
        mask = prob.states(p)[:, 3] < prob.v_floor
        p, it, nf = lm_normal(prob, p, mask=mask, max_iter=100)
        it2 += it
        nf2 += nf
        Jp = exact(p)
        if Jp < best_J:
            best_p, best_J = p, Jp
        if np.array_equal(mask, prob.states(p)[:, 3] < prob.v_floor):
            break
    # Finish on the exact cost (LM on the true max(0, ·) residual).
    p, it, nf = lm_normal(prob, best_p, max_iter=50)
    it2 += it
    nf2 += nf
    if exact(p) < best_J:
        best_p, best_J = p, exact(p)
    if verbose:
        print(f"    presolve: LM {it1} it / {nf1} fev -> J = {exact(p1):.15e}; active-set "
              f"{outer} rounds, {it2} it / {nf2} fev -> J = {best_J:.15e}")
    return best_p


def solve_case(case, dt, settings, verbose=True):
    prob = Problem(case["xy"], case["ref"], dt, settings)
    starts = [("raw-inversion", guess_from(prob.xy, dt)),
              ("smoothed-inversion", guess_from(smooth(prob.xy, 21), dt)),
              ("smoothed51-inversion", guess_from(smooth(prob.xy, 51), dt))]
    pre = []
    for label, p0 in starts:
        t0 = time.time()
        if verbose:
            print(f"  start {label}: J0 = {float(np.sum(prob.residuals(p0) ** 2)):.6e}")
        p1 = presolve(prob, p0, verbose)
        pre.append((float(np.sum(prob.residuals(p1) ** 2)), label, p1, time.time() - t0))
    J_pre = min(t[0] for t in pre)
    best = None
    for Jp, label, p1, t_pre in pre:
        # Polish every start whose pre-solved cost is within 1 % of the best one; a start
        # stuck in a clearly worse basin is reported and not polished.
        if Jp > 1.01 * J_pre:
            if verbose:
                print(f"  {label}: pre-solved J = {Jp:.15e} > 1.01 x best, not polished")
            continue
        t0 = time.time()
        res = least_squares(prob.residuals, p1, jac=prob.jacobian, method="trf",
                            tr_solver="exact", x_scale="jac",
                            ftol=1e-15, xtol=1e-15, gtol=1e-15, max_nfev=200)
        J = 2.0 * res.cost
        if verbose:
            print(f"  {label}: least_squares J = {J:.15e}  nfev = {res.nfev}  "
                  f"njev = {res.njev}  status = {res.status}  "
                  f"optimality = {res.optimality:.3e}  "
                  f"(pre-solve {t_pre:.1f} s, polish {time.time() - t0:.1f} s)")
        if best is None or J < best[0]:
            best = (J, res, label)
    J, res, label = best
    if verbose:
        print(f"  kept {label}")
    z0, w = prob.split(res.x)
    states = rollout(z0, w, dt)
    return prob, {
        "name": case["name"],
        "cost": prob.cost_direct(z0, w, states),
        "z0": [float(t) for t in z0],
        "w": [[float(q), float(j)] for q, j in w],
        "states": [[float(t) for t in row] for row in states],
        "nfev": int(res.nfev),
        "status": int(res.status),
        "optimality": float(res.optimality),
    }, label


def run(inp_path, out_path):
    with open(inp_path) as fh:
        inp = json.load(fh)
    dt = float(inp["dt"])
    settings = inp["settings"]
    out_cases = []
    probs = []
    for case in inp["cases"]:
        print(f"case {case['name']} (T = {len(case['xy'])})")
        t0 = time.time()
        prob, oc, label = solve_case(case, dt, settings)
        el = time.time() - t0
        st = np.array(oc["states"])
        disp = np.hypot(st[:, 0] - prob.xy[:, 0], st[:, 1] - prob.xy[:, 1])
        print(f"  result: J = {oc['cost']:.15e}  nfev = {oc['nfev']}  "
              f"status = {oc['status']}  optimality = {oc['optimality']:.3e}")
        print(f"  displacement RMSE = {math.sqrt(np.mean(disp ** 2)):.6e} m  "
              f"max = {disp.max():.6e} m  min v = {st[:, 3].min():.6e}  "
              f"time = {el:.1f} s")
        out_cases.append(oc)
        probs.append(prob)
    out = {"dt": inp["dt"], "settings": settings, "cases": out_cases}
    with open(out_path, "w") as fh:
        json.dump(out, fh)
    # Verification from the written file.
    with open(out_path) as fh:
        back = json.load(fh)
    for prob, c in zip(probs, back["cases"]):
        st = np.array(c["states"])
        r1 = rollout(c["z0"], c["w"], dt)
        r2 = rollout_plain(c["z0"], c["w"], dt)
        J = prob.cost_direct(c["z0"], c["w"], r2)
        print(f"verify {c['name']}: max |rollout - states| = {np.abs(r1 - st).max():.3e}, "
              f"independent rollout = {np.abs(r2 - st).max():.3e}, "
              f"cost rel. diff = {abs(J - c['cost']) / c['cost']:.3e}")


# ---------------------------------------------------------------------------------------
# Self-test: Jacobian vs finite differences
# ---------------------------------------------------------------------------------------

def selftest():
    rng = np.random.default_rng(7)
    dt = 0.04
    T = 25
    settings = {"w_q": 4e-3, "w_j": 1e-6, "w_v": 1e6, "v_floor": 1.0,
                "prior": [0.3, 0.2, 1e-2, 1e-3, 1e-4, 1e-5]}
    z0 = np.array([1.0, -2.0, 0.7, 2.1, 0.05, -1.5])
    w = np.stack([rng.normal(0, 0.5, T - 1), rng.normal(0, 3.0, T - 1)], axis=1)
    truth = rollout(z0, w, dt)
    xy = truth[:, :2] + rng.normal(0, 0.05, (T, 2))
    ref = z0 + rng.normal(0, 0.1, 6)
    prob = Problem(xy, ref, dt, settings)
    p = np.concatenate([z0, w.ravel()]) + rng.normal(0, 1e-3, prob.nvar)
    v = prob.states(p)[:, 3]
    print(f"selftest: T = {T}, v in [{v.min():.3f}, {v.max():.3f}], "
          f"{int(np.sum(v < settings['v_floor']))} frames below v_floor")
    assert np.min(np.abs(v - settings["v_floor"])) > 1e-3, "pick a point off the kink"
    Ja = prob.jacobian(p)
    Jn = np.zeros_like(Ja)
    for i in range(prob.nvar):
        hstep = 1e-6 * max(1.0, abs(p[i]))
        pp, pm = p.copy(), p.copy()
        pp[i] += hstep
        pm[i] -= hstep
        Jn[:, i] = (prob.residuals(pp) - prob.residuals(pm)) / (2 * hstep)
    err = np.abs(Ja - Jn).max()
    scale = np.abs(Ja).max()
    print(f"selftest: max |J_analytic - J_fd| = {err:.3e} (max |J| = {scale:.3e}, "
          f"rel {err / scale:.3e})")
    d = np.abs(rollout(z0, w, dt) - rollout_plain(z0, w, dt)).max()
    print(f"selftest: max |rollout - rollout_plain| = {d:.3e}")
    ok = err / scale < 1e-6 and d < 1e-12
    print("selftest:", "PASS" if ok else "FAIL")
    return ok


# ---------------------------------------------------------------------------------------
# Synthetic inputs
# ---------------------------------------------------------------------------------------

def make_synthetic(out_path):
    dt = 0.04
    T = 350
    rng = np.random.default_rng(20240611)
    settings = {"w_q": 4e-3, "w_j": 1e-6, "w_v": 1e6, "v_floor": 1e-3,
                "prior": [0.0, 0.0, 1e-6, 1e-6, 1e-6, 1e-6]}
    t = np.arange(T) * dt
    # (1) circle arc, radius 25 m, 8 m/s, counter-clockwise, centred at the origin.
    R, V = 25.0, 8.0
    phi = V * t / R
    arc = np.stack([R * np.sin(phi), R * (1.0 - np.cos(phi))], axis=1)
    normal = np.stack([-np.sin(phi), np.cos(phi)], axis=1)  # left normal of the heading
    noise1 = rng.normal(0.0, 0.02, (T, 2))
    xy1 = arc + noise1
    # (2) the same plus a sign-alternating ±5 cm zigzag along the normal.
    sign = np.where(np.arange(T) % 2 == 0, 1.0, -1.0)
    xy2 = arc + noise1 + 0.05 * sign[:, None] * normal
    # (3) decelerate to standstill, stand 2 s, pull away (straight, heading 0.3 rad).
    def speed(tt):
        V0 = 6.0
        if tt < 3.0:
            return V0
        if tt < 7.0:
            return V0 * 0.5 * (1.0 + math.cos(math.pi * (tt - 3.0) / 4.0))
        if tt < 9.0:
            return 0.0
        if tt < 13.0:
            return V0 * 0.5 * (1.0 - math.cos(math.pi * (tt - 9.0) / 4.0))
        return V0

    # distance by fine trapezoid integration
    sub = 200
    dist = np.zeros(T)
    for k in range(1, T):
        ts = np.linspace(t[k - 1], t[k], sub + 1)
        vs = np.array([speed(tt) for tt in ts])
        dist[k] = dist[k - 1] + np.trapezoid(vs, ts)
    hd = 0.3
    line = np.stack([5.0 + dist * math.cos(hd), -3.0 + dist * math.sin(hd)], axis=1)
    xy3 = line + rng.normal(0.0, 0.02, (T, 2))
    cases = []
    for name, xy in [("arc_noise", xy1), ("arc_zigzag", xy2), ("stop_and_go", xy3)]:
        ref = invert(xy, dt)[0]
        cases.append({"name": name, "xy": xy.tolist(), "ref": [float(r) for r in ref]})
    with open(out_path, "w") as fh:
        json.dump({"dt": dt, "settings": settings, "cases": cases}, fh)
    print(f"wrote {out_path}: {[c['name'] for c in cases]}")


def main(argv):
    if len(argv) == 2 and argv[1] == "--selftest":
        return 0 if selftest() else 1
    if len(argv) == 3 and argv[1] == "--make-synthetic":
        make_synthetic(argv[2])
        return 0
    if len(argv) == 3:
        run(argv[1], argv[2])
        return 0
    print(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
