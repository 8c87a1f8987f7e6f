#!/usr/bin/env python3
"""Compares a scenario's verdict with CommonRoad's criticality library (CriMe) and with the
files the export writes, pair by pair.

    crime_check.py [--near M] [--json OUT.json] CASE_DIR [CASE_DIR ...]

Run it with the python of a virtual environment holding tests/reference/requirements-crime.txt
(commonroad-crime 0.4.5 on commonroad-io 2024.3). Each CASE_DIR holds `scenario.json` and the
CommonRoad replay `scenario.replay.cr.xml` (the ego an obstacle, id 100000 + its trackId), as
`pita mine`, `pita search` and `pita generate --format json,commonroad --out DIR` write them.

For every pair of the verdict (`verdict.pairs`) whose minimum distance is at most --near
metres (default 15):

1. Distance: CriMe's DCE (distance of closest encounter between the obstacles' shapes) on
   the replay file read with `lanelet_assignment=True`. CriMe 0.4.5 assumes trajectories
   start at time step 0, so the ego and the other are cropped to their shared steps and
   renumbered from 0 (their lanelet assignments with them; where the ego's centre is on no
   lanelet at the first step, its shape's lanelets, else the nearest lanelet, start CriMe's
   curvilinear frame). CriMe rounds DCE to 0.01 m. A pair agrees when |ours - DCE| <= 0.015 m
   (the rounding plus 0.01 m). Differences a written definition explains are counted apart:
   - `last step`: our minimum falls on the last shared step, which CriMe's loop leaves out;
   - `pedestrian`: commonroad-io 2024.3 draws a pedestrian's circle (radius 0.35 m in the
     file) at half its radius, so CriMe's distance is ours + 0.175 m (within 0.015 m); where
     we touch (ours 0), CriMe's is 0.175 m less the overlap, between 0 and 0.175 m.
   Anything else is a disagreement (exit 1).
2. PET, recomputed here from the scenario JSON alone (the ego's states and the other road
   users as written, clipped to the window): over the pairs of centre positions (ego at
   frame i, other at frame j, both in the file) closer than half the sum of the two widths
   (vehicles their box width, a bicycle 0.6 m, a pedestrian 0.7 m), the smallest
   |i - j| * 0.04 s. It must equal the verdict's `pet` exactly (to 1e-9 s), both absent
   included: the verdict's PET is judged within the window (`CriticalityOptions::pet_window`).

Prints one line per case and a summary; --json writes every pair's figures. Exit status: 0
when every pair agrees or is explained, 1 otherwise, 2 when the tools cannot run.
"""

import copy
import json
import logging
import math
import os
import sys
import time
import warnings

warnings.filterwarnings("ignore")
logging.disable(logging.CRITICAL)

try:
    import numpy as np
    from commonroad.common.file_reader import CommonRoadFileReader
    from commonroad.prediction.prediction import TrajectoryPrediction
    from commonroad.scenario.obstacle import DynamicObstacle
    from commonroad.scenario.state import InitialState
    from commonroad.scenario.trajectory import Trajectory
    from commonroad_crime.data_structure.configuration import CriMeConfiguration
    from commonroad_crime.measure import DCE
except ImportError as e:
    print(f"crime_check.py: {e}: run with a python that has requirements-crime.txt", file=sys.stderr)
    sys.exit(2)

OBSTACLE_ID_BASE = 100000
EGO_ID, OTHER_ID = 9_000_001, 9_000_002  # the cropped pair's ids: no lanelet has them
DT = 0.04
TOL = 0.015
PED_RADIUS_GAP = 0.175
WIDTH = {"pedestrian": 0.7, "bicycle": 0.6}


def states(ob):
    return [ob.initial_state] + list(ob.prediction.trajectory.state_list)


def cropped(sc, ob, a, b, new_id):
    """`ob` between time steps a and b, renumbered from 0, with its lanelet assignments."""
    st = [copy.deepcopy(x) for x in states(ob) if a <= x.time_step <= b]
    for x in st:
        x.time_step -= a
    init = InitialState(time_step=0, position=st[0].position, orientation=st[0].orientation,
                        velocity=getattr(st[0], "velocity", 0.0) or 0.0,
                        acceleration=getattr(st[0], "acceleration", 0.0) or 0.0,
                        yaw_rate=0.0, slip_angle=0.0)
    pr = ob.prediction

    def shift(d):
        return {k - a: set(v) for k, v in (d or {}).items() if a <= k <= b}

    cla, sla = shift(pr.center_lanelet_assignment), shift(pr.shape_lanelet_assignment)
    if ob.initial_state.time_step == a:
        cla[0] = set(ob.initial_center_lanelet_ids or ())
        sla[0] = set(ob.initial_shape_lanelet_ids or ())
    if not cla.get(0):
        ids = sla.get(0) or set(sc.lanelet_network.find_lanelet_by_position([st[0].position])[0])
        if not ids:
            ids = {min(sc.lanelet_network.lanelets,
                       key=lambda l: np.min(np.linalg.norm(l.center_vertices - st[0].position,
                                                           axis=1))).lanelet_id}
        cla[0] = set(ids)
    return DynamicObstacle(
        new_id, ob.obstacle_type, ob.obstacle_shape, init,
        TrajectoryPrediction(Trajectory(1, st[1:]), ob.obstacle_shape,
                             center_lanelet_assignment=cla, shape_lanelet_assignment=sla),
        initial_center_lanelet_ids=cla.get(0), initial_shape_lanelet_ids=sla.get(0))


def width(cls, w):
    return WIDTH.get(cls, w)


def pet_from_file(ego, other):
    """Our PET from the written positions: (value, ego frame) or None."""
    r = 0.5 * (width(ego["class"], ego["width"]) + width(other["class"], other["width"]))
    if r <= 0.0:
        return None
    e = np.array([[s["frame"], s["x"], s["y"]] for s in ego["states"]])
    o = np.array([[s["frame"], s["x"], s["y"]] for s in other["states"]])
    if len(e) == 0 or len(o) == 0:
        return None
    d2 = (e[:, None, 1] - o[None, :, 1]) ** 2 + (e[:, None, 2] - o[None, :, 2]) ** 2
    close = d2 < r * r
    if not close.any():
        return None
    gaps = np.abs(e[:, None, 0] - o[None, :, 0]) * DT
    gaps = np.where(close, gaps, np.inf)
    k = np.unravel_index(np.argmin(gaps), gaps.shape)
    return float(gaps[k]), int(e[k[0], 0])


def check_case(case, near, report):
    s = json.load(open(os.path.join(case, "scenario.json")))
    t0 = time.time()
    sc, _ = CommonRoadFileReader(os.path.join(case, "scenario.replay.cr.xml")).open(
        lanelet_assignment=True)
    ego = sc.obstacle_by_id(OBSTACLE_ID_BASE + s["ego"]["track_id"])
    if ego is None:
        print(f"{case}: no ego obstacle in the replay")
        return 2
    others = {o["track_id"]: o for o in s["others"]}
    counts = {"agree": 0, "last step": 0, "pedestrian": 0, "disagree": 0, "pet ok": 0,
              "pet differs": 0}
    rows = []
    for p in s["verdict"]["pairs"]:
        oid = p["other_track_id"]
        other = others.get(oid)
        row = {"other": oid, "class": other["class"] if other else None,
               "ours": p["min_distance"]["value"], "frame": p["min_distance"]["frame"]}
        # PET from the file, every pair.
        mine = pet_from_file(s["ego"], other) if other else None
        theirs = p.get("pet")
        same = (mine is None and theirs is None) or (
            mine is not None and theirs is not None and abs(mine[0] - theirs["value"]) < 1e-9)
        counts["pet ok" if same else "pet differs"] += 1
        row["pet"] = theirs["value"] if theirs else None
        row["pet_from_file"] = mine[0] if mine else None
        if not same:
            print(f"  {case}: PET with {oid}: verdict {theirs}, from the file {mine}")
        if p["min_distance"]["value"] > near:
            rows.append(row)
            continue
        ob = sc.obstacle_by_id(OBSTACLE_ID_BASE + oid)
        es, os_ = states(ego), states(ob)
        a = max(es[0].time_step, os_[0].time_step)
        b = min(es[-1].time_step, os_[-1].time_step)
        if b - a < 2:
            rows.append(row)
            continue
        sc2 = copy.deepcopy(sc)
        for o in list(sc2.dynamic_obstacles):
            sc2.remove_obstacle(o)
        sc2.add_objects([cropped(sc, ego, a, b, EGO_ID), cropped(sc, ob, a, b, OTHER_ID)])
        cfg = CriMeConfiguration()
        cfg.update(ego_id=EGO_ID, sce=sc2)
        dce = DCE(cfg).compute(OTHER_ID, 0, verbose=False)
        row["dce"] = dce
        last = s["window"]["first"] + b
        diff = dce - row["ours"]
        if abs(diff) <= TOL:
            kind = "agree"
        elif row["frame"] == last and diff > 0:
            kind = "last step"
        elif row["class"] == "pedestrian" and (
                abs(diff - PED_RADIUS_GAP) <= TOL
                or (row["ours"] == 0.0 and -TOL <= dce <= PED_RADIUS_GAP + TOL)):
            kind = "pedestrian"
        else:
            kind = "disagree"
            print(f"  {case}: distance to {oid} ({row['class']}): ours {row['ours']:.4f} m at "
                  f"frame {row['frame']}, CriMe's DCE {dce} (shared steps {a}..{b})")
        row["kind"] = kind
        counts[kind] += 1
        rows.append(row)
    report[case] = {"counts": counts, "pairs": rows}
    print(f"{case}: {len(rows)} pairs, {sum(counts[k] for k in ('agree', 'last step', 'pedestrian', 'disagree'))} "
          f"within {near} m: distance {counts['agree']} agree, {counts['last step']} last step, "
          f"{counts['pedestrian']} pedestrian, {counts['disagree']} disagree; PET from the file "
          f"{counts['pet ok']}/{len(rows)} exact ({time.time() - t0:.1f} s)")
    return 1 if counts["disagree"] or counts["pet differs"] else 0


def main(argv):
    near, json_out = 15.0, None
    if "--near" in argv:
        i = argv.index("--near")
        near = float(argv[i + 1])
        del argv[i:i + 2]
    if "--json" in argv:
        i = argv.index("--json")
        json_out = argv[i + 1]
        del argv[i:i + 2]
    if not argv or any(a.startswith("-") for a in argv):
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        return 2
    report, codes = {}, []
    for case in argv:
        try:
            codes.append(check_case(case, near, report))
        except Exception as e:
            print(f"{case}: CriMe failed: {type(e).__name__}: {e}")
            codes.append(2)
    total = {}
    for r in report.values():
        for k, v in r["counts"].items():
            total[k] = total.get(k, 0) + v
    print("all: " + ", ".join(f"{k} {v}" for k, v in total.items()))
    if json_out:
        with open(json_out, "w") as f:
            json.dump(report, f, indent=1)
    return 2 if 2 in codes else 1 if 1 in codes else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
