#!/usr/bin/env python3
"""Reads pita's CommonRoad export with commonroad-io and the Drivability Checker (pycrcc)
and compares it with the scenario JSON it was made from.

    commonroad_check.py SCENARIO_JSON CR_XML [CR_XML ...]

SCENARIO_JSON is the scenario's `scenario.json` (format pita-scenario/N); each CR_XML is a
CommonRoad file exported from it: the planner's file (`scenario.cr.xml`, recognised by its
planning problem) and/or the replay (`scenario.replay.cr.xml`, no planning problem).

For every file (read with commonroad-io's CommonRoadFileReader):
  - the dynamic obstacles are exactly the road users of `others[]` (id 100000 + trackId),
    plus the ego (100000 + ego trackId) in the replay and never in the planner's file;
  - every obstacle exists (occupancy_at_time is not None) exactly at the time steps where
    the JSON has a pose (step = frame - window.first): a road user entering late has no
    phantom at step 0, one that leaves has none after it;
  - at each of those steps its occupancy has the road user's body (pita's Body::of, in
    src/dataset/body.rs; mirrored by body() here): a pedestrian is a Circle of radius
    0.35 m centred on its position (commonroad circles have no orientation: the state's
    orientation is compared instead), a bicycle a 1.8 x 0.6 m Rectangle when rounD gives it
    no size, a vehicle a Rectangle of its recorded length and width (> 0.05 m; else 2.2 x
    0.8 m for a motorcycle, 4.5 x 1.8 m for the others); its centre, orientation and size,
    and its state's velocity, match the JSON to the file's precision: the exporter writes
    positions and velocities with 4 decimals (tolerance 5e-5 m, m/s), orientations with 5
    (5e-6 rad, compared modulo 2 pi) and sizes and radii with 3 (5e-4 m);
  - in the planner's file, planning problem 900000 + ego trackId starts from the ego's first
    state at time step 0 and its goal is the ego's last position (3 m) in the last second.

Then pycrcc (commonroad_dc's create_collision_object: one TimeVariantCollisionObject per
obstacle) collides the ego with every other obstacle at every time step. The ego comes from
the replay file when one is given, else from the JSON rounded as the exporter rounds it; the
others from the planner's file when given, else from the replay. The steps in collision are
compared, per pair, with the JSON's `verdict.contacts` (frames first_frame..=last_frame):
  - a step pita counts as contact and pycrcc does not see is a disagreement (pita counts only
    overlaps deeper than min_contact_depth, 1 cm, far above the export's rounding);
  - a step pycrcc sees and pita does not is tolerated only where the two bodies, as the JSON
    has them, overlap by at most min_contact_depth + 1 mm (penetration depth recomputed
    here as pita's parry contact query returns it: for two rectangles the minimum
    translation distance, by the separating-axis theorem; for a rectangle and a circle the
    radius minus the signed distance from the centre to the rectangle; for two circles the
    sum of the radii minus the centre distance; the 1 mm covers the export's rounding, at
    most ~0.75 mm on a pair). pycrcc counts touching bodies as colliding, pita needs 1 cm.
  - every road user is compared, vehicles, pedestrians and bicycles alike: pita checks the
    ego's contacts with all of them.

Prints a summary; exits 0 when everything agrees, 1 on a disagreement (each one printed as a
FAIL line), 2 when the files cannot be read.
"""

import json
import math
import os
import sys
import warnings

POS_TOL = 5e-5 + 1e-9  # 4 decimals
ANGLE_TOL = 5e-6 + 1e-9  # 5 decimals
SIZE_TOL = 5e-4 + 1e-9  # 3 decimals
ROUNDING_SLACK = 1e-3  # bound of the rounding's effect on a pair's overlap depth (m)
OBSTACLE_ID_BASE = 100_000
PLANNING_ID_BASE = 900_000
DT = 0.04
VRUS = {"pedestrian", "bicycle"}
CR_TYPE = {
    "car": "car",
    "van": "car",
    "truck": "truck",
    "trailer": "truck",
    "bus": "bus",
    "motorcycle": "motorcycle",
    "bicycle": "bicycle",
    "pedestrian": "pedestrian",
}


PEDESTRIAN_RADIUS = 0.35  # pita::dataset::body::PEDESTRIAN_RADIUS
BICYCLE_SIZE = (1.8, 0.6)  # pita::dataset::body::BICYCLE_SIZE


def body(cls, length, width):
    """pita::dataset::Body::of: the body of a road user of class `cls` whose recorded box is
    `length` x `width` (rounD gives VRUs zero sizes): ("circle", radius) or
    ("rect", length, width)."""
    known = length > 0.05 and width > 0.05
    if cls == "pedestrian":
        return ("circle", PEDESTRIAN_RADIUS)
    if cls == "bicycle" and not known:
        return ("rect",) + BICYCLE_SIZE
    if known:
        return ("rect", length, width)
    if cls == "motorcycle":
        return ("rect", 2.2, 0.8)
    return ("rect", 4.5, 1.8)


def body_text(b):
    return f"circle r {b[1]:.3f}" if b[0] == "circle" else f"{b[1]:.3f}×{b[2]:.3f}"


def angle_diff(a, b):
    d = (a - b) % (2 * math.pi)
    return min(d, 2 * math.pi - d)


def corners(x, y, th, length, width):
    c, s = math.cos(th), math.sin(th)
    hl, hw = length / 2, width / 2
    return [
        (x + c * dx - s * dy, y + s * dx + c * dy)
        for dx, dy in ((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw))
    ]


def rect_depth(a, b):
    """Penetration depth of two oriented boxes (x, y, theta, length, width): the smallest
    projection overlap over the four face normals (the minimum translation distance); <= 0
    when they are apart or touch."""
    pa, pb = corners(*a), corners(*b)
    depth = math.inf
    for th in (a[2], b[2]):
        for ax in ((math.cos(th), math.sin(th)), (-math.sin(th), math.cos(th))):
            qa = [p[0] * ax[0] + p[1] * ax[1] for p in pa]
            qb = [p[0] * ax[0] + p[1] * ax[1] for p in pb]
            depth = min(depth, min(max(qa), max(qb)) - max(min(qa), min(qb)))
    return depth


def signed_distance(px, py, rect):
    """Distance from (px, py) to the oriented box (x, y, theta, length, width): positive
    outside, minus the distance to the nearest side inside (parry's point projection)."""
    x, y, th, length, width = rect
    c, s = math.cos(th), math.sin(th)
    dx, dy = px - x, py - y
    u, v = c * dx + s * dy, -s * dx + c * dy
    ex, ey = abs(u) - length / 2, abs(v) - width / 2
    if ex <= 0 and ey <= 0:
        return max(ex, ey)
    return math.hypot(max(ex, 0.0), max(ey, 0.0))


def overlap_depth(a, b):
    """Penetration depth of two footprints, ("rect", x, y, theta, length, width) or
    ("circle", x, y, radius), as parry's contact query gives it (positive = overlap; <= 0
    when they are apart or touch)."""
    if a[0] == "rect" and b[0] == "rect":
        return rect_depth(a[1:], b[1:])
    if a[0] == "circle" and b[0] == "circle":
        return a[3] + b[3] - math.hypot(a[1] - b[1], a[2] - b[2])
    rect, circle = (a, b) if a[0] == "rect" else (b, a)
    return circle[3] - signed_distance(circle[1], circle[2], rect[1:])


class Report:
    def __init__(self):
        self.failures = []
        self.lines = []

    def fail(self, msg):
        self.failures.append(msg)

    def info(self, msg):
        self.lines.append(msg)


def pita_users(s):
    """Track id -> (class, body (as body() gives it), {step: pose})."""
    first = s["window"]["first"]
    users = {}
    ego = s["ego"]
    users[ego["track_id"]] = (
        ego["class"],
        body(ego["class"], ego["length"], ego["width"]),
        {e["frame"] - first: e for e in ego["states"]},
    )
    for o in s["others"]:
        users[o["track_id"]] = (
            o["class"],
            body(o["class"], o["length"], o["width"]),
            {p["frame"] - first: p for p in o["states"]},
        )
    return users


def check_file(path, s, users, rep):
    """Reads one exported file; returns (kind, {track id: DynamicObstacle})."""
    from commonroad.common.file_reader import CommonRoadFileReader
    from commonroad.geometry.shape import Circle, Rectangle

    name = os.path.basename(path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scenario, pps = CommonRoadFileReader(path).open()
    for w in {str(w.message) for w in caught}:
        rep.info(f"{name}: commonroad-io warns: {w}")
    kind = "planner" if pps.planning_problem_dict else "replay"
    ego_id = s["ego"]["track_id"]
    n = s["window"]["last"] - s["window"]["first"] + 1
    if abs(scenario.dt - DT) > 1e-12:
        rep.fail(f"{name}: timeStepSize {scenario.dt}, expected {DT}")
    if scenario.static_obstacles:
        rep.fail(f"{name}: {len(scenario.static_obstacles)} static obstacles, expected none")

    expected = {o["track_id"] for o in s["others"]}
    if kind == "replay":
        expected.add(ego_id)
    got = {}
    for ob in scenario.dynamic_obstacles:
        got[ob.obstacle_id - OBSTACLE_ID_BASE] = ob
    if kind == "planner" and ego_id in got:
        rep.fail(
            f"{name}: the ego (track {ego_id}) is dynamic obstacle "
            f"{OBSTACLE_ID_BASE + ego_id} of the planner's file: a planner collides with "
            "itself at t = 0"
        )
    for tid in sorted(expected - set(got)):
        rep.fail(f"{name}: road user {tid} (obstacle {OBSTACLE_ID_BASE + tid}) is missing")
    for tid in sorted(set(got) - expected - {ego_id}):
        rep.fail(f"{name}: obstacle {OBSTACLE_ID_BASE + tid} is no road user of the scenario")

    max_dpos = max_dth = 0.0
    occupancies = late = one_step = 0
    for tid in sorted(expected & set(got)):
        ob = got[tid]
        cls, b, poses = users[tid]
        steps = sorted(poses)
        if steps != list(range(steps[0], steps[-1] + 1)):
            rep.fail(f"{name}: road user {tid}: frames in the JSON are not consecutive")
        if steps[0] > 0:
            late += 1
        if len(steps) == 1:
            one_step += 1
        if ob.obstacle_type.value != CR_TYPE[cls]:
            rep.fail(f"{name}: road user {tid}: type {ob.obstacle_type.value}, class {cls}")
        if ob.initial_state.time_step != steps[0]:
            rep.fail(
                f"{name}: road user {tid}: initial state at step "
                f"{ob.initial_state.time_step}, first pose at step {steps[0]}"
            )
        present = [k for k in range(0, n + 5) if ob.occupancy_at_time(k) is not None]
        if present != steps:
            phantom = sorted(set(present) - set(steps))
            missing = sorted(set(steps) - set(present))
            rep.fail(
                f"{name}: road user {tid} exists at {len(present)} steps, pita has "
                f"{len(steps)} (steps {steps[0]}..{steps[-1]}): phantom at "
                f"{phantom[:5]}{'…' if len(phantom) > 5 else ''}, missing at "
                f"{missing[:5]}{'…' if len(missing) > 5 else ''}"
            )
        bad = 0
        for k in steps:
            occ = ob.occupancy_at_time(k)
            st = ob.state_at_time(k)
            if occ is None or st is None:
                continue
            p = poses[k]
            shp = occ.shape
            want = Circle if b[0] == "circle" else Rectangle
            if not isinstance(shp, want):
                rep.fail(
                    f"{name}: road user {tid} ({cls}) step {k}: occupancy is a "
                    f"{type(shp).__name__}, expected a {want.__name__} ({body_text(b)})"
                )
                break
            occupancies += 1
            dpos = max(abs(shp.center[0] - p["x"]), abs(shp.center[1] - p["y"]))
            if b[0] == "circle":
                # A circle has no orientation; the state's, where it has one, still counts.
                got_th = getattr(st, "orientation", None)
                dsize = abs(shp.radius - b[1])
                shape_text = f"circle r {shp.radius:.3f}"
            else:
                got_th = shp.orientation
                dsize = max(abs(shp.length - b[1]), abs(shp.width - b[2]))
                shape_text = f"{shp.length:.3f}×{shp.width:.3f}"
            dth = 0.0 if got_th is None else angle_diff(got_th, p["theta"])
            dv = abs(st.velocity - p["v"])
            max_dpos, max_dth = max(max_dpos, dpos), max(max_dth, dth)
            if dpos > POS_TOL or dth > ANGLE_TOL or dv > POS_TOL or dsize > SIZE_TOL:
                bad += 1
                if bad <= 3:
                    th_text = "none" if got_th is None else f"{got_th:.6f}"
                    rep.fail(
                        f"{name}: road user {tid} step {k}: occupancy centre "
                        f"({shp.center[0]:.5f}, {shp.center[1]:.5f}) θ {th_text} "
                        f"{shape_text} v {st.velocity:.5f}; pita "
                        f"({p['x']:.5f}, {p['y']:.5f}) θ {p['theta']:.6f} "
                        f"{body_text(b)} v {p['v']:.5f}"
                    )
        if bad > 3:
            rep.fail(f"{name}: road user {tid}: {bad} steps off in all")

    pp_note = ""
    if kind == "planner":
        pp_note = check_planning_problem(name, pps, s, n, rep)
    rep.info(
        f"{name} [{kind}]: {len(got)} dynamic obstacles"
        f"{' (ego included)' if ego_id in got else ' (no ego)'}, {occupancies} occupancies "
        f"match pita's poses (max |Δpos| {max_dpos:.1e} m, max |Δθ| {max_dth:.1e} rad); "
        f"{late} enter after step 0 (initial state at the entry step), {one_step} present at "
        f"one step only{pp_note}"
    )
    return kind, got


def check_planning_problem(name, pps, s, n, rep):
    ego = s["ego"]
    want = PLANNING_ID_BASE + ego["track_id"]
    ids = sorted(pps.planning_problem_dict)
    if ids != [want]:
        rep.fail(f"{name}: planning problems {ids}, expected [{want}]")
        return ""
    pp = pps.planning_problem_dict[want]
    st, e0, e1 = pp.initial_state, ego["states"][0], ego["states"][-1]
    if st.time_step != 0:
        rep.fail(f"{name}: planning problem starts at step {st.time_step}")
    if (
        max(abs(st.position[0] - e0["x"]), abs(st.position[1] - e0["y"])) > POS_TOL
        or angle_diff(st.orientation, e0["theta"]) > ANGLE_TOL
        or abs(st.velocity - e0["v"]) > POS_TOL
    ):
        rep.fail(
            f"{name}: planning problem's initial state ({st.position[0]}, {st.position[1]}) "
            f"θ {st.orientation} v {st.velocity} is not the ego's first state"
        )
    goal = pp.goal.state_list[0]
    last = n - 1
    t = goal.time_step
    if (t.start, t.end) != (max(last - 25, 0), max(last, 1)):
        rep.fail(f"{name}: goal time {t.start}..{t.end}, expected {max(last - 25, 0)}..{last}")
    c = goal.position
    if (
        abs(getattr(c, "radius", 0.0) - 3.0) > 1e-9
        or max(abs(c.center[0] - e1["x"]), abs(c.center[1] - e1["y"])) > POS_TOL
    ):
        rep.fail(f"{name}: goal region is not 3 m around the ego's last position")
    return f"; planning problem {want} from the ego's first state"


def ego_from_json(s):
    """The ego as the exporter writes it (rounded), as a pycrcc time-variant object."""
    import commonroad_dc.pycrcc as pycrcc

    ego = s["ego"]
    b = body(ego["class"], ego["length"], ego["width"])
    tvo = pycrcc.TimeVariantCollisionObject(ego["states"][0]["frame"] - s["window"]["first"])
    for e in ego["states"]:
        x, y = round(e["x"], 4), round(e["y"], 4)
        if b[0] == "circle":  # the ego is a vehicle; kept for completeness
            tvo.append_obstacle(pycrcc.Circle(round(b[1], 3), x, y))
        else:
            tvo.append_obstacle(
                pycrcc.RectOBB(round(b[1], 3) / 2, round(b[2], 3) / 2, round(e["theta"], 5), x, y)
            )
    return tvo


def compare_contacts(s, users, files, rep):
    from commonroad_dc.collision.collision_detection.pycrcc_collision_dispatch import (
        create_collision_object,
    )

    ego_id = s["ego"]["track_id"]
    first = s["window"]["first"]
    verdict = s.get("verdict") or {}
    thresholds = verdict.get("thresholds") or {}
    min_depth = thresholds.get("min_contact_depth", 0.01)
    replay = next((g for k, g in files if k == "replay" and ego_id in g), None)
    others_src = next((g for k, g in files if k == "planner"), None) or files[0][1]
    if replay is not None:
        ego_tvo, ego_src = create_collision_object(replay[ego_id]), "the replay file"
    else:
        ego_tvo, ego_src = ego_from_json(s), "the JSON (rounded as exported)"

    pita = {}
    for c in verdict.get("contacts") or []:
        tid = c["other_track_id"]
        span = range(c["first_frame"] - first, c["last_frame"] - first + 1)
        pita.setdefault(tid, set()).update(span)
        if tid not in users:
            continue
        # pita's own depth, recomputed: a note, not a failure, where it differs.
        mine = max(
            (
                overlap_depth(pose(users, ego_id, k), pose(users, tid, k))
                for k in span
                if k in users[tid][2] and k in users[ego_id][2]
            ),
            default=-math.inf,
        )
        if abs(mine - c["max_depth"]) > 1e-4:
            rep.info(
                f"  note: contact with {c['other_track_id']} frames {c['first_frame']}.."
                f"{c['last_frame']}: pita's max depth {c['max_depth']:.5f} m, recomputed "
                f"{mine:.5f} m"
            )
    for tid in sorted(set(pita) - set(users)):
        rep.fail(f"pita has a contact with track {tid}, which is no road user of the scenario")

    pairs = agreed = tolerated = 0
    pita_steps = sum(len(v) for v in pita.values())
    cr_steps = 0
    vru_pairs = 0
    shallow_pairs = []
    for tid in sorted(t for t in users if t != ego_id):
        cls = users[tid][0]
        ob = others_src.get(tid)
        if ob is None:
            continue  # reported missing by check_file
        tvo = create_collision_object(ob)
        hits = set()
        for k in range(tvo.time_start_idx(), tvo.time_end_idx() + 1):
            a, b = ego_tvo.obstacle_at_time(k), tvo.obstacle_at_time(k)
            if a is not None and b is not None and a.collide(b):
                hits.add(k)
        pairs += 1
        vru_pairs += cls in VRUS
        cr_steps += len(hits)
        want = pita.get(tid, set())
        agreed += len(hits & want)
        for k in sorted(want - hits):
            rep.fail(
                f"pair ego–{tid} ({cls}) step {k} (frame {first + k}): pita has a contact "
                f"(depth {overlap_depth(pose(users, ego_id, k), pose(users, tid, k)):.4f} m), "
                "pycrcc sees none"
            )
        shallow = []
        for k in sorted(hits - want):
            d = overlap_depth(pose(users, ego_id, k), pose(users, tid, k))
            if d <= min_depth + ROUNDING_SLACK:
                shallow.append(d)
            else:
                rep.fail(
                    f"pair ego–{tid} ({cls}) step {k} (frame {first + k}): pycrcc collides, "
                    f"pita has no contact though the bodies overlap by {d:.4f} m "
                    f"(> {min_depth} m + {ROUNDING_SLACK} m rounding)"
                )
        if shallow:
            tolerated += len(shallow)
            shallow_pairs.append(f"{tid} ({len(shallow)} steps, deepest {max(shallow):.4f} m)")
    rep.info(
        f"pycrcc vs pita (ego from {ego_src}): {pairs} ego–road-user pairs ({vru_pairs} with "
        f"pedestrians or bicycles); pita contacts at "
        f"{pita_steps} pair-steps ({len(pita)} pairs), pycrcc collisions at {cr_steps}, "
        f"{agreed} in both; {tolerated} pycrcc-only steps tolerated (overlap ≤ "
        f"{min_depth} m + {ROUNDING_SLACK} m)"
    )
    if shallow_pairs:
        rep.info("  pycrcc-only, shallower than pita's contact depth: " + "; ".join(shallow_pairs))


def pose(users, tid, k):
    """The footprint of road user `tid` at step k, as the JSON has it: ("rect", x, y, theta,
    length, width) or ("circle", x, y, radius)."""
    _, b, poses = users[tid]
    p = poses[k]
    if b[0] == "circle":
        return ("circle", p["x"], p["y"], b[1])
    return ("rect", p["x"], p["y"], p["theta"], b[1], b[2])


def main(argv):
    if len(argv) < 3 or argv[1] in ("-h", "--help"):
        print(__doc__.strip().split("\n\n")[1], file=sys.stderr)
        return 2
    try:
        with open(argv[1], "rb") as f:
            s = json.loads(f.read().decode("utf-8-sig"))
        if not str(s.get("format", "")).startswith("pita-scenario/"):
            raise ValueError(f"format {s.get('format')!r} is no pita scenario")
        users = pita_users(s)
    except (OSError, ValueError, KeyError) as e:
        print(f"commonroad_check: {argv[1]}: {e}", file=sys.stderr)
        return 2
    try:
        import commonroad.common.file_reader  # noqa: F401
        import commonroad_dc.pycrcc  # noqa: F401
    except ImportError as e:
        print(
            f"commonroad_check: {e}: needs tests/reference/requirements-commonroad.txt "
            "(.ci/run installs it; run with $PITA_CR_PYTHON)",
            file=sys.stderr,
        )
        return 2
    rep = Report()
    files = []
    for path in argv[2:]:
        try:
            files.append(check_file(path, s, users, rep))
        except Exception as e:  # noqa: BLE001 - commonroad-io raises anything on bad input
            print(f"commonroad_check: {path}: commonroad-io cannot read it: {e!r}", file=sys.stderr)
            return 2
    compare_contacts(s, users, files, rep)
    w = s["window"]
    print(
        f"commonroad_check: {os.path.basename(argv[1])}: ego track {s['ego']['track_id']}, "
        f"frames {w['first']}..{w['last']}, {len(s['others'])} other road users"
    )
    for line in rep.lines:
        print("  " + line)
    for msg in rep.failures:
        print("FAIL: " + msg)
    print("ok" if not rep.failures else f"{len(rep.failures)} disagreements")
    return 1 if rep.failures else 0


if __name__ == "__main__":
    code = main(sys.argv)
    sys.stdout.flush()
    sys.stderr.flush()
    # pycrcc's nanobind bindings report leaked instances at interpreter teardown; skip it.
    os._exit(code)
