#!/usr/bin/env python3
"""Checks OpenDRIVE files with ASAM's OpenDRIVE checker and reads them back with pyxodr.

    xodr_check.py [-v] [--json OUT.json] FILE.xodr[=MAP.xml[,TRACKS.csv]] ...

Run it with the python of a virtual environment holding tests/reference/requirements-xodr.txt
(asam-qc-opendrive 1.0.0, bundle "xodrBundle" v1.0.0-rc.1, on asam-qc-baselib 1.1.0; pyxodr
0.1.3 and shapely for the read-back).

1. ASAM's checker, as tests/reference/xosc_check.py runs the OpenSCENARIO one: a qc-framework
   configuration naming the file, `python -m qc_opendrive.main -c config.xml` in a fresh
   temporary directory, the result (.xqar) read with qc_baselib. All 21 checkers run; one
   whose rule is newer than the file's version is SKIPPED (for a 1.7 file:
   junctions.connection.one_link_to_incoming, a 1.8 rule). Prints checkers completed /
   skipped / failed to run and issues by level, one line per ERROR and WARNING issue.

2. With `=MAP.xml` (the CommonRoad lanelet map the .xodr was written from), an independent
   read-back: pyxodr's RoadNetwork samples every road's lanes (0.1 m), and each road is
   mapped back to its lanelet by the road name the writer gives (`lanelet ID`, `lanelet ID
   head|tail` for junction pieces). Measured, for the lanelets of the lane types in
   LANE_TYPES:
   - boundary distance: every point of each lanelet's left and right bound (resampled at
     0.5 m) to the nearest rebuilt lane boundary of its own roads: median and 95th
     percentile (the maximum is printed, not bounded: OpenDRIVE lane edges are offsets
     perpendicular to the reference line, which cannot follow a bound far shorter than the
     other);
   - IoU of the road areas: the union of the lanelet polygons against the union of the
     rebuilt lane polygons, per lane type group (driving; everything);
   - links: each lanelet successor link (A -> B) counts as kept when a road of A links a road
     of B directly (road link) or through a junction connection (incoming road of A,
     connecting road linking to B, or the connecting road being a piece of A or B). Links of
     the map that no road network can hold are counted apart and listed: a lanelet that is
     its own successor, and ends more than 0.5 m apart on either bound (Kackertstrasse has
     six, all sidewalks and borders, 1.7 to 59 m apart);
   - with `,TRACKS.csv` (a rounD tracks file of the same location, with tracksMeta beside it):
     the share of vehicle positions (cars, vans, trucks, buses, every 5th frame) inside a
     driving lane of the .xodr whose direction at that point is within 60 degrees of the
     vehicle's heading.
   Goals (exit 1 when missed): boundary median <= 0.05 m, p95 <= 0.3 m, IoU >= 0.97, links
   >= 99 %, on-lane >= 99 %.

--json writes every file's figures to OUT.json. Exit status: 0 when every file has no
ERROR-level issue and meets the goals, 1 otherwise, 2 when a tool cannot run.
"""

import json
import math
import os
import re
import sys

BUNDLE = "xodrBundle"
GOALS = {"median": 0.05, "p95": 0.3, "iou": 0.97, "links": 0.99, "on_lane": 0.99}
SNAP = 0.5  # m: map links whose ends lie farther apart are not representable (opendrive.rs)
VEHICLES = {"car", "van", "truck", "bus", "trailer", "truck_bus", "motorcycle"}

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
try:
    import asam_qc
except ImportError as e:
    print(f"xodr_check.py: {e}: run with a python that has requirements-xodr.txt", file=sys.stderr)
    sys.exit(2)


def asam_check(path, verbose, report):
    """ASAM's OpenDRIVE checker on one file: 0, 1 or 2 as the exit status."""
    return asam_qc.run(path, BUNDLE, "qc_opendrive", verbose, report)


def read_lanelets(path):
    """{id: (left, right, successors, types)} of a CommonRoad lanelet file."""
    import xml.etree.ElementTree as ET
    out = {}
    for l in ET.parse(path).getroot().iter("lanelet"):
        def bound(tag):
            return [(float(p.find("x").text), float(p.find("y").text))
                    for p in l.find(tag).iter("point")]
        succ = [int(s.attrib["ref"]) for s in l.findall("successor")]
        types = [t.text.strip() for t in l.findall("laneletType")]
        out[int(l.attrib["id"])] = (bound("leftBound"), bound("rightBound"), succ, types)
    return out


def lane_group(types):
    """The OpenDRIVE lane type the writer gives a lanelet's types (export/opendrive.rs)."""
    t = set(types)
    if t & {"crosswalk", "sidewalk"}:
        return "sidewalk"
    if "border" in t:
        return "border"
    if "bicycleLane" in t:
        return "biking"
    if "busLane" in t:
        return "bus"
    if "restricted" in t:
        return "restricted"
    if t & {"urban", "intersection", "country", "highway"}:
        return "driving"
    return "none"


def resample(pts, step):
    import numpy as np
    pts = np.asarray(pts, float)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(int(cum[-1] / step), 1) + 1
    s = np.linspace(0.0, cum[-1], n)
    return np.stack([np.interp(s, cum, pts[:, 0]), np.interp(s, cum, pts[:, 1])], axis=1)


def read_back(path, map_path, tracks_path, report):
    """pyxodr read-back figures against the lanelet map: True when the goals are met."""
    import numpy as np
    from shapely.geometry import LineString, Point, Polygon
    from shapely.ops import unary_union
    from shapely.strtree import STRtree
    from pyxodr.road_objects.network import RoadNetwork
    import xml.etree.ElementTree as ET

    lanelets = read_lanelets(map_path)
    # pyxodr cannot sample a road shorter than its resolution: the maps' few lanelets of a
    # few centimetres are read from a second, finer network.
    network = RoadNetwork(path, resolution=0.1)
    fine = {str(r.id): r for r in RoadNetwork(path, resolution=0.002).get_roads()}
    roads = [fine[str(r.id)] if float(r.road_xml.attrib["length"]) < 1.0 else r
             for r in network.get_roads()]
    xml = ET.parse(path).getroot()
    name_of = {r.attrib["id"]: r.attrib.get("name", "") for r in xml.iter("road")}
    lanelet_of = {}
    for rid, name in name_of.items():
        m = re.fullmatch(r"lanelet (\d+)( head| tail)?", name)
        if m:
            lanelet_of[rid] = int(m.group(1))

    # Rebuilt lanes: boundary lines and polygons per lanelet.
    lines, polys, driving_lanes = {}, {}, []
    for road in roads:
        lid = lanelet_of.get(str(road.id))
        if lid is None:
            continue
        ref = road.reference_line
        for section in road.lane_sections:
            inner = section.get_offset_line(get_z=False) if hasattr(section, "get_offset_line") else ref
            for lane in section.lanes:
                outer = np.asarray(lane.boundary_line)[:, :2]
                # The inner edge of lane -1 is the section's offset (reference) line.
                inner2 = np.asarray(inner)[:, :2]
                lines.setdefault(lid, []).extend([LineString(inner2), LineString(outer)])
                poly = Polygon(np.concatenate([inner2, outer[::-1]])).buffer(0)
                polys.setdefault(lid, []).append(poly)
                if lane.type == "driving":
                    flow = np.asarray(lane.traffic_flow_line)[:, :2]
                    driving_lanes.append((poly, flow))

    dists, missing = [], []
    area = {"driving": ([], []), "all": ([], [])}
    for lid, (left, right, _succ, types) in lanelets.items():
        group = lane_group(types)
        orig = Polygon(list(left) + list(reversed(right))).buffer(0)
        area["all"][0].append(orig)
        if group == "driving":
            area["driving"][0].append(orig)
        if lid not in lines:
            missing.append(lid)
            continue
        rebuilt = unary_union(lines[lid])
        for bound in (left, right):
            for p in resample(bound, 0.5):
                dists.append(rebuilt.distance(Point(p)))
        area["all"][1].extend(polys[lid])
        if group == "driving":
            area["driving"][1].extend(polys[lid])
    dists = np.asarray(dists)
    ious = {}
    for key, (a, b) in area.items():
        ua, ub = unary_union(a), unary_union(b)
        ious[key] = ua.intersection(ub).area / ua.union(ub).area

    # Links, from the file itself: road links, and junction connections.
    road_links = set()
    for r in xml.iter("road"):
        link = r.find("link")
        for tag in ("predecessor", "successor"):
            el = link.find(tag) if link is not None else None
            if el is not None and el.attrib.get("elementType") == "road":
                road_links.add((r.attrib["id"], tag, el.attrib["elementId"]))
    succ_of = {}
    for rid, tag, other in road_links:
        a, b = (rid, other) if tag == "successor" else (other, rid)
        succ_of.setdefault(a, set()).add(b)
    for j in xml.iter("junction"):
        for c in j.iter("connection"):
            inc, con = c.attrib["incomingRoad"], c.attrib["connectingRoad"]
            succ_of.setdefault(inc, set()).add(con)
    kept = total = 0
    lost, apart, selfs = [], [], []
    for lid, (l1, r1, succ, _t) in lanelets.items():
        for s in succ:
            if s not in lanelets:
                continue
            if s == lid:
                selfs.append(f"{lid}->{s}")
                continue
            l2, r2 = lanelets[s][0], lanelets[s][1]
            gap = max(math.dist(l1[-1], l2[0]), math.dist(r1[-1], r2[0]))
            if gap > SNAP:
                # No continuous road network can link ends this far apart.
                apart.append(f"{lid}->{s} ({gap:.1f} m, {lane_group(_t)})")
                continue
            total += 1
            ok = False
            for a in [r for r, l in lanelet_of.items() if l == lid]:
                for b in succ_of.get(a, ()):
                    if lanelet_of.get(b) == s:
                        ok = True
                    elif lanelet_of.get(b) in (lid, s):
                        # A connecting road cut off A or B: follow it one more link.
                        if any(lanelet_of.get(c) == s for c in succ_of.get(b, ())):
                            ok = True
            kept += ok
            if not ok:
                lost.append(f"{lid}->{s}")
    links = kept / total if total else 1.0

    on_lane = None
    if tracks_path:
        import csv
        meta_path = tracks_path.replace("_tracks.csv", "_tracksMeta.csv")
        with open(meta_path, newline="") as f:
            cls = {int(r["trackId"]): r["class"] for r in csv.DictReader(f)}
        tree = STRtree([p for p, _ in driving_lanes])
        inside = n = 0
        with open(tracks_path, newline="") as f:
            for k, r in enumerate(csv.DictReader(f)):
                if cls.get(int(r["trackId"])) not in VEHICLES or int(r["frame"]) % 5:
                    continue
                n += 1
                p = Point(float(r["xCenter"]), float(r["yCenter"]))
                h = math.radians(float(r["heading"]))
                for i in tree.query(p):
                    poly, flow = driving_lanes[i]
                    if not poly.covers(p):
                        continue
                    d = np.hypot(flow[:, 0] - p.x, flow[:, 1] - p.y)
                    k2 = int(np.argmin(d))
                    a, b = flow[max(k2 - 1, 0)], flow[min(k2 + 1, len(flow) - 1)]
                    lane_h = math.atan2(b[1] - a[1], b[0] - a[0])
                    if math.cos(lane_h - h) > 0.5:
                        inside += 1
                        break
        on_lane = inside / n if n else 1.0

    med, p95 = float(np.median(dists)), float(np.percentile(dists, 95))
    figures = {
        "roads": len(roads), "junctions": len(list(xml.iter("junction"))),
        "lanelets": len(lanelets), "lanelets_missing": missing,
        "boundary_median": med, "boundary_p95": p95, "boundary_max": float(dists.max()),
        "iou_driving": ious["driving"], "iou_all": ious["all"],
        "links": links, "links_total": total, "links_lost": lost,
        "map_links_apart": apart, "map_self_links": selfs, "on_lane": on_lane,
    }
    report["read_back"] = figures
    ok = (med <= GOALS["median"] and p95 <= GOALS["p95"] and ious["driving"] >= GOALS["iou"]
          and ious["all"] >= GOALS["iou"] and links >= GOALS["links"] and not missing
          and (on_lane is None or on_lane >= GOALS["on_lane"]))
    print(f"  read back ({len(roads)} roads, {figures['junctions']} junctions): boundary median "
          f"{med:.3f} m, p95 {p95:.3f} m, max {dists.max():.2f} m; IoU driving "
          f"{ious['driving']:.4f}, all {ious['all']:.4f}; links {kept}/{total}"
          + (f" (lost {', '.join(lost[:10])})" if lost else "")
          + (f"; not representable: {len(apart)} map links between ends apart "
             f"[{', '.join(apart)}], {len(selfs)} self-links" if apart or selfs else "")
          + (f"; on a driving lane, heading along it: {on_lane:.4f}" if on_lane is not None else "")
          + (f"; lanelets without a road: {missing}" if missing else "")
          + (" -> OK" if ok else " -> GOAL MISSED"))
    return ok


def main(argv):
    verbose = "-v" in argv
    argv = [a for a in argv if a != "-v"]
    json_out = None
    if "--json" in argv:
        i = argv.index("--json")
        json_out = argv[i + 1]
        del argv[i:i + 2]
    if not argv or any(a.startswith("-") for a in argv):
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        return 2
    codes, reports = [], {}
    for arg in argv:
        path, _, extra = arg.partition("=")
        map_path, _, tracks = extra.partition(",")
        path = os.path.abspath(path)
        if not os.path.isfile(path):
            print(f"{path}: no such file")
            codes.append(2)
            continue
        report = reports.setdefault(path, {})
        code = asam_check(path, verbose, report)
        if map_path and code != 2:
            try:
                if not read_back(path, map_path, tracks or None, report):
                    code = max(code, 1)
            except Exception as e:  # a reader that cannot read the file is a failure
                print(f"  read back failed: {type(e).__name__}: {e}")
                code = max(code, 1)
        codes.append(code)
    if json_out:
        with open(json_out, "w") as f:
            json.dump(reports, f, indent=1)
    return 2 if 2 in codes else 1 if 1 in codes else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
