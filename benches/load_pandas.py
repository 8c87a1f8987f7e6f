#!/usr/bin/env python3
"""Baseline for benches/load.rs: time pandas.read_csv on the same rounD recording.

Usage: python3 benches/load_pandas.py DIR [REC]

Prints the best of 5 runs for NN_tracks.csv alone and for all three CSVs
(tracks, tracksMeta, recordingMeta), in seconds and rows/s. Compare with
`cargo bench --bench load` (set RAYON_NUM_THREADS=2 for a 2-core comparison).
"""

import os
import sys
import time


def best_of(n, fn):
    best = float("inf")
    result = None
    for _ in range(n):
        t0 = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - t0)
    return best, result


def main():
    if len(sys.argv) < 2 or sys.argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        return 2
    directory = sys.argv[1]
    rec = int(sys.argv[2]) if len(sys.argv) > 2 else 0
    try:
        import pandas as pd
    except ImportError:
        print("pandas is not installed (pip install pandas)", file=sys.stderr)
        return 1

    tracks = os.path.join(directory, f"{rec:02d}_tracks.csv")
    tracks_meta = os.path.join(directory, f"{rec:02d}_tracksMeta.csv")
    recording_meta = os.path.join(directory, f"{rec:02d}_recordingMeta.csv")
    for p in (tracks, tracks_meta, recording_meta):
        if not os.path.exists(p):
            print(
                f"{p} not found. Create the data with:\n"
                "    cargo run --release -- synth --location 0 --minutes 40 --seed 1 --out bench-data",
                file=sys.stderr,
            )
            return 1

    size_mb = os.path.getsize(tracks) / 1e6
    print(f"pandas {pd.__version__}, {tracks} ({size_mb:.1f} MB)")

    t, df = best_of(5, lambda: pd.read_csv(tracks))
    rows = len(df)
    print(f"read_csv tracks.csv:      {t:.3f} s  {rows / t:,.0f} rows/s  {size_mb / t:.0f} MB/s  ({rows} rows)")

    def read_all():
        return (
            pd.read_csv(tracks),
            pd.read_csv(tracks_meta),
            pd.read_csv(recording_meta),
        )

    t, _ = best_of(5, read_all)
    print(f"read_csv all three CSVs:  {t:.3f} s  {rows / t:,.0f} rows/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
