#!/usr/bin/env python3
"""A textbook time to collision, from the written scenario alone, against our verdict's.

    ttc_check.py [--horizon S] [--json OUT.json] CASE_DIR_OR_SCENARIO_JSON [...]

Reads each `scenario.json` (`pita mine`, `pita search`, `pita generate --format json`) and,
for every pair of the verdict, recomputes the smallest time to collision over the frames
the ego and the other road user share, independently of our code (numpy only; ours casts
parry's shapes):

- bodies: the ego's box (`ego.length` x `ego.width`, centred, along `theta`); the other's
  box (its `length` x `width`; rounD's VRUs have 0: cyclists 1.8 x 0.6 m, pedestrians a
  circle of radius 0.35 m, as in `pita::dataset::body`);
- velocities, held constant from each frame: the ego's `v` along `theta` of its states (a
  projected scenario; a raw one: central differences of its positions); the other's
  central differences of its written positions (one-sided at its first and last frame);
- TTC at a frame: the first t in [0, horizon] at which the bodies, moved at those
  velocities, touch: the separating-axis test over time for two boxes (exact for convex
  polygons under translation); for a box and a circle the circle's centre against the box
  grown by the radius (two slabs and four corner circles). 0 where they touch already.

The pair's figure is the smallest over the shared frames. At the window's first and last
frame our verdict uses the recorded track's central difference for the other's velocity,
which the clipped file cannot give: a verdict minimum there is compared as `edge` (ours may
be smaller than the file allows; it must not be larger than the reference elsewhere).

Per pair: `agree` (within --tol, default 0.01 s, or both none), `edge` (above), `disagree`.
Exit status 0 when nothing disagrees; prints one line per case and the differences' median
and maximum; --json writes every pair.
"""
import json
import os
import sys

import numpy as np

DT = 0.04
PED_RADIUS = 0.35
BICYCLE = (1.8, 0.6)


def body(cls, length, width):
    """('box', L, W) or ('circle', R), as pita::dataset::body::Body::of."""
    known = length > 0.05 and width > 0.05
    if cls == "pedestrian":
        return ("circle", PED_RADIUS)
    if cls == "bicycle" and not known:
        return ("box", *BICYCLE)
    if known:
        return ("box", length, width)
    if cls == "motorcycle":
        return ("box", 2.2, 0.8)
    return ("box", 4.5, 1.8)


def corners(c, th, length, width):
    u = np.array([np.cos(th), np.sin(th)])
    n = np.array([-u[1], u[0]])
    hl, hw = length / 2, width / 2
    return np.array([c + s * hl * u + t * hw * n for s, t in ((1, 1), (1, -1), (-1, -1), (-1, 1))])


def box_box(ca, tha, a, cb, thb, b, r, horizon):
    """First t in [0, horizon] at which box B moving at r (relative) touches box A."""
    pa, pb = corners(ca, tha, *a), corners(cb, thb, *b)
    lo, hi = 0.0, horizon
    for th in (tha, thb):
        for ax in (np.array([np.cos(th), np.sin(th)]), np.array([-np.sin(th), np.cos(th)])):
            amin, amax = (pa @ ax).min(), (pa @ ax).max()
            bmin, bmax = (pb @ ax).min(), (pb @ ax).max()
            s = r @ ax
            # Overlap on this axis: bmin + t s <= amax and bmax + t s >= amin.
            if abs(s) < 1e-12:
                if bmin > amax or bmax < amin:
                    return None
                continue
            t1, t2 = (amax - bmin) / s, (amin - bmax) / s
            t_in, t_out = min(t1, t2), max(t1, t2)
            lo, hi = max(lo, t_in), min(hi, t_out)
            if lo > hi:
                return None
    return lo


def ray_circle(p, d, c, rad):
    """First t >= 0 of p + t d inside the circle (c, rad), or None."""
    m = p - c
    if m @ m <= rad * rad:
        return 0.0
    a, b, cc = d @ d, 2 * (m @ d), m @ m - rad * rad
    disc = b * b - 4 * a * cc
    if a < 1e-24 or disc < 0 or b >= 0:
        return None
    return (-b - np.sqrt(disc)) / (2 * a)


def ray_aabb(p, d, hx, hy):
    """First t >= 0 of p + t d inside [-hx, hx] x [-hy, hy], or None."""
    lo, hi = 0.0, np.inf
    for k, h in ((0, hx), (1, hy)):
        if abs(d[k]) < 1e-12:
            if abs(p[k]) > h:
                return None
            continue
        t1, t2 = (-h - p[k]) / d[k], (h - p[k]) / d[k]
        lo, hi = max(lo, min(t1, t2)), min(hi, max(t1, t2))
        if lo > hi:
            return None
    return lo


def box_circle(ca, tha, a, cb, rad, r, horizon):
    """First t in [0, horizon] at which a circle moving at r (relative) touches box A."""
    u = np.array([np.cos(tha), np.sin(tha)])
    n = np.array([-u[1], u[0]])
    rot = np.array([u, n])
    p, d = rot @ (cb - ca), rot @ r
    hl, hw = a[0] / 2, a[1] / 2
    ts = [ray_aabb(p, d, hl + rad, hw), ray_aabb(p, d, hl, hw + rad)]
    ts += [ray_circle(p, d, np.array([sx * hl, sy * hw]), rad) for sx in (-1, 1) for sy in (-1, 1)]
    ts = [t for t in ts if t is not None and t <= horizon]
    return min(ts) if ts else None


def series(states):
    f = np.array([s["frame"] for s in states])
    xy = np.array([[s["x"], s["y"]] for s in states], dtype=float)
    th = np.array([s["theta"] for s in states], dtype=float)
    return f, xy, th


def gradient(xy):
    if len(xy) < 2:
        return np.zeros_like(xy)
    return np.gradient(xy, DT, axis=0)


def pair_ttc(ego, eb, ev, other, horizon):
    """(min TTC, its frame, min over frames off the window's edges, its frame)."""
    fe, xe, te = ego
    fo, xo, to = other["series"]
    vo = gradient(xo)
    ob = other["body"]
    idx_o = {int(f): i for i, f in enumerate(fo)}
    best, best_in = (None, None), (None, None)
    for i, f in enumerate(fe):
        j = idx_o.get(int(f))
        if j is None:
            continue
        r = vo[j] - ev[i]
        if ob[0] == "box":
            t = box_box(xe[i], te[i], eb, xo[j], to[j], ob[1:], r, horizon)
        else:
            t = box_circle(xe[i], te[i], eb, xo[j], ob[1], r, horizon)
        if t is None:
            continue
        if best[0] is None or t < best[0]:
            best = (t, int(f))
        if i not in (0, len(fe) - 1) and (best_in[0] is None or t < best_in[0]):
            best_in = (t, int(f))
    return best + best_in


def check(path, horizon, tol, report):
    s = json.load(open(path))
    e = s["ego"]
    ego = series(e["states"])
    eb = body(e["class"], e["length"], e["width"])
    if eb[0] != "box":
        print(f"{path}: the ego is not a box", file=sys.stderr)
        return 2
    eb = eb[1:]
    if s["provenance"].get("output", "projected") == "projected":
        v = np.array([st["v"] for st in e["states"]])
        ev = np.stack([v * np.cos(ego[2]), v * np.sin(ego[2])], axis=1)
    else:
        ev = gradient(ego[1])
    others = {}
    for o in s["others"]:
        others[o["track_id"]] = {"series": series(o["states"]),
                                 "body": body(o["class"], o["length"], o["width"])}
    counts = {"agree": 0, "edge": 0, "disagree": 0}
    edges = (s["window"]["first"], s["window"]["last"])
    rows, diffs = [], []
    for p in s["verdict"]["pairs"]:
        oid = p["other_track_id"]
        ours = p.get("min_ttc")
        o = others.get(oid)
        if o is None:
            continue
        t, f, t_in, f_in = pair_ttc(ego, eb, ev, o, horizon)
        row = {"other": oid, "ours": ours and ours["value"], "ours_frame": ours and ours["frame"],
               "reference": t, "frame": f, "reference_off_edges": t_in}
        if ours is None:
            kind = "agree" if t is None else "disagree"
            if t is not None and f in edges and t_in is None:
                kind = "edge"
        elif ours["frame"] in edges:
            # Ours may use a velocity the file cannot give there; it must not exceed the
            # reference anywhere the file does give it.
            kind = "edge" if t_in is None or ours["value"] <= t_in + tol else "disagree"
        elif t_in is not None and abs(t_in - ours["value"]) <= tol:
            kind = "agree"
            diffs.append(abs(t_in - ours["value"]))
        else:
            kind = "disagree"
        if kind == "disagree":
            print(f"  {path}: TTC with {oid}: ours {ours}, reference {t} at frame {f} "
                  f"({t_in} at {f_in} off the window's edges)")
        row["kind"] = kind
        counts[kind] += 1
        rows.append(row)
    report[path] = {"counts": counts, "pairs": rows, "diffs": diffs}
    print(f"{path}: {len(rows)} pairs: TTC {counts['agree']} agree, {counts['edge']} at the "
          f"window's edge, {counts['disagree']} disagree")
    return 1 if counts["disagree"] else 0


def main(argv):
    horizon, tol, json_out = 5.0, 0.01, None
    for flag in ("--horizon", "--tol", "--json"):
        if flag in argv:
            i = argv.index(flag)
            val = argv[i + 1]
            del argv[i:i + 2]
            if flag == "--horizon":
                horizon = float(val)
            elif flag == "--tol":
                tol = float(val)
            else:
                json_out = val
    if not argv:
        print(__doc__, file=sys.stderr)
        return 2
    report, status = {}, 0
    for a in argv:
        path = os.path.join(a, "scenario.json") if os.path.isdir(a) else a
        status = max(status, check(path, horizon, tol, report))
    diffs = [d for c in report.values() for d in c["diffs"]]
    n = {k: sum(c["counts"][k] for c in report.values()) for k in ("agree", "edge", "disagree")}
    med = f"{np.median(diffs):.5f}" if diffs else "-"
    mx = f"{max(diffs):.5f}" if diffs else "-"
    print(f"all: {sum(n.values())} pairs: {n['agree']} agree (|ours - reference| median {med} s, "
          f"max {mx} s), {n['edge']} at the window's edge, {n['disagree']} disagree")
    if json_out:
        with open(json_out, "w") as f:
            json.dump(report, f, indent=1)
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
