#!/usr/bin/env python3
"""The pair search against mining, pair by pair (issue: "Find the edge case from the editor").

For each rounD folder given: `pita mine --target collision` (default budget) finds
collisions; every (recording, ego, other) in their contacts is a pair. For each pair,
`pita search --target collision --seconds S --candidates 1` runs, and the time to its first
candidate is read from its output. Then near-miss and TTC targets on the same pairs
(`--near-miss D`, `--ttc S`): the candidate's own figure against the asked one.

    python3 benches/search_pairs.py --pita target/debug/pita assets/sample /tmp/unseen \
        --out /tmp/search-pairs.json

Prints one table per target and writes every pair's figures to --out.
"""

import argparse
import json
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def run(cmd):
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        return None, p.stderr.strip().splitlines()[-1:] or ["failed"]
    return p.stdout, None


def pairs_of(pita, data, tmp, max_pairs):
    out = Path(tmp) / ("mine-" + Path(data).name)
    t0 = time.time()
    stdout, err = run([pita, "mine", "--data", data, "--target", "collision", "--out",
                       str(out), "--format", "json", "--force"])
    if err:
        sys.exit(f"mine on {data}: {err}")
    m = json.load(open(out / "manifest.json"))
    pairs = sorted({(e["recording_id"], e["track_id"], o) for e in m["entries"]
                    for o in e["contacts"]})
    print(f"{data}: mine found {len(m['entries'])} cases, {len(pairs)} pairs "
          f"in {time.time() - t0:.1f} s", file=sys.stderr)
    if max_pairs and len(pairs) > max_pairs:
        # Evenly over the sorted pairs: every recording of the folder is represented.
        step = len(pairs) / max_pairs
        pairs = [pairs[int(i * step)] for i in range(max_pairs)]
    return pairs


CAND = re.compile(r"^candidate after ([0-9.]+) s")


def search(pita, data, pair, target, seconds, tmp, extra=()):
    r, t, o = pair
    out = Path(tmp) / f"s-{r}-{t}-{o}"
    stdout, err = run([pita, "search", "--data", data, "--recording", str(r), "--track",
                       str(t), "--against", str(o), "--target", target, "--seconds",
                       str(seconds), "--candidates", "1", "--format", "json", "--out",
                       str(out), "--force", *extra])
    if err:
        return {"error": err[0]}
    # The time to the first candidate shown (each is printed when found; a later, better
    # one may replace it in the final list), and to the first clean one: candidates that
    # also touch a third road user are listed after the clean ones.
    found = [(float(c.group(1)), "also touches" not in line) for line in stdout.splitlines()
             if (c := CAND.match(line))]
    first = min((s for s, _ in found), default=None)
    first_clean = min((s for s, ok in found if ok), default=None)
    figures = None
    if first is not None:
        man = json.load(open(out / "manifest.json"))
        e = man["entries"][0]
        scen = json.load(open(next((out / e["dir"]).glob("*.json"))))
        v = scen["verdict"]
        pair_fig = next((p for p in v["pairs"] if p["other_track_id"] == o), None)
        figures = {
            "distance": pair_fig["min_distance"]["value"] if pair_fig else None,
            "ttc": (pair_fig.get("min_ttc") or {}).get("value") if pair_fig else None,
            "pet": (pair_fig.get("pet") or {}).get("value") if pair_fig else None,
            "contacts": [c["other_track_id"] for c in v["contacts"]],
            "feasibility": v["feasibility"],
        }
    return {"first": first, "first_clean": first_clean, "figures": figures}


def pct(xs, q):
    xs = sorted(xs)
    if not xs:
        return float("nan")
    k = (len(xs) - 1) * q
    lo, hi = int(k), min(int(k) + 1, len(xs) - 1)
    return xs[lo] + (xs[hi] - xs[lo]) * (k - lo)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("data", nargs="+")
    ap.add_argument("--pita", default="target/debug/pita")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--near-miss", type=float, default=0.5)
    ap.add_argument("--ttc", type=float, default=1.0)
    ap.add_argument("--max-pairs", type=int, default=0, help="per folder, evenly spread (0: all)")
    ap.add_argument("--allow-others", action="store_true", help="pass --allow-others to search")
    ap.add_argument("--targets", default="collision,near-miss,ttc")
    ap.add_argument("--out", default="search-pairs.json")
    a = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for data in a.data:
            for pair in pairs_of(a.pita, data, tmp, a.max_pairs):
                row = {"data": data, "pair": pair}
                for target in a.targets.split(","):
                    spec = {"collision": "collision",
                            "near-miss": f"near-miss:{a.near_miss}",
                            "ttc": f"ttc:{a.ttc}"}[target]
                    extra = ["--allow-others"] if a.allow_others else []
                    row[target] = search(a.pita, data, pair, spec, a.seconds, tmp, extra)
                rows.append(row)
                print(json.dumps(row), file=sys.stderr)
    json.dump(rows, open(a.out, "w"), indent=1)
    print(f"{len(rows)} pairs; {a.seconds} s budget each\n")
    print("| target | solved | median first (s) | p90 first (s) | within tolerance of solved "
          "| solved clean (no third road user touched) |")
    print("|---|---|---|---|---|---|")
    for target in a.targets.split(","):
        res = [r[target] for r in rows if target in r]
        solved = [x for x in res if x.get("first") is not None]
        firsts = [x["first"] for x in solved]
        tol = "—"
        if target == "near-miss":
            ok = [x for x in solved if x["figures"]["distance"] is not None
                  and abs(x["figures"]["distance"] - a.near_miss) <= 0.2]
            tol = f"{len(ok)}/{len(solved)}"
        if target == "ttc":
            ok = [x for x in solved if x["figures"]["ttc"] is not None
                  and abs(x["figures"]["ttc"] - a.ttc) <= 0.1]
            tol = f"{len(ok)}/{len(solved)}"
        clean = [x for x in res if x.get("first_clean") is not None]
        print(f"| {target} | {len(solved)}/{len(res)} ({100 * len(solved) / max(1, len(res)):.1f} %) "
              f"| {statistics.median(firsts) if firsts else float('nan'):.2f} "
              f"| {pct(firsts, 0.9):.2f} | {tol} | {len(clean)}/{len(res)} |")


if __name__ == "__main__":
    main()
