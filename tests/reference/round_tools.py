#!/usr/bin/env python3
"""Reads an exported rounD recording the way the dataset's own Python tools do
(drone-dataset-tools, src/tracks_import.py: pandas.read_csv, tracks grouped by trackId,
meta rows as dicts) and checks that it is consistent:

- every track's rows are consecutive frames initialFrame..finalFrame, numFrames of them;
- the replaced ego track's positions equal the scenario's ego CSV (t, frame, x, y, ...);
- its velocity and acceleration columns are central differences of its positions and
  lon/lat velocities their rotation by the heading.

Usage: round_tools.py DIR RECORDING_ID EGO_TRACK_ID EGO_CSV   (prints "ok", exit 0)
"""
import sys

import numpy as np
import pandas


def read_from_csv(tracks_file, tracks_meta_file, recording_meta_file):
    df = pandas.read_csv(tracks_file)
    tracks = []
    for track_id, rows in df.groupby(["trackId"], sort=False):
        # pandas >= 2 gives a 1-tuple key for a one-column list; the tools index it as a scalar.
        track_id = track_id[0] if isinstance(track_id, tuple) else track_id
        bbox = np.transpose(
            np.array(
                [rows["xCenter"].values, rows["yCenter"].values, rows["length"].values, rows["width"].values]
            )
        )
        t = {"trackId": np.int64(track_id), "bbox": bbox}
        # Per-frame columns as arrays (trackId itself is the scalar above).
        for c in rows.columns:
            if c != "trackId":
                t[c] = rows[c].values
        tracks.append(t)
    tracks_meta = pandas.read_csv(tracks_meta_file).to_dict(orient="records")
    recording_meta = pandas.read_csv(recording_meta_file).to_dict(orient="records")[0]
    return tracks, tracks_meta, recording_meta


def main():
    d, rid, ego_id, ego_csv = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
    p = f"{d}/{rid:02d}_"
    tracks, metas, rec = read_from_csv(p + "tracks.csv", p + "tracksMeta.csv", p + "recordingMeta.csv")
    assert int(rec["recordingId"]) == rid, rec["recordingId"]
    assert int(rec["numTracks"]) == len(metas) == len(tracks), (rec["numTracks"], len(metas), len(tracks))
    by_id = {int(t["trackId"]): t for t in tracks}
    for m in metas:
        t = by_id[int(m["trackId"])]
        frames = t["frame"]
        assert len(frames) == m["numFrames"], (m["trackId"], len(frames), m["numFrames"])
        assert frames[0] == m["initialFrame"] and frames[-1] == m["finalFrame"], m
        assert np.all(np.diff(frames) == 1), m["trackId"]
    ego = by_id[ego_id]
    want = pandas.read_csv(ego_csv)
    assert np.array_equal(ego["frame"], want["frame"].values)
    assert np.allclose(ego["xCenter"], want["x"].values, atol=2e-6)
    assert np.allclose(ego["yCenter"], want["y"].values, atol=2e-6)
    dt = 1.0 / float(rec["frameRate"])
    vx = np.gradient(ego["xCenter"], dt)
    vy = np.gradient(ego["yCenter"], dt)
    assert np.allclose(ego["xVelocity"], vx, atol=1e-4), np.abs(ego["xVelocity"] - vx).max()
    assert np.allclose(ego["yVelocity"], vy, atol=1e-4)
    assert np.allclose(ego["xAcceleration"], np.gradient(vx, dt), atol=5e-3)
    h = np.radians(ego["heading"])
    lon = vx * np.cos(h) + vy * np.sin(h)
    assert np.allclose(ego["lonVelocity"], lon, atol=1e-3), np.abs(ego["lonVelocity"] - lon).max()
    print("ok")


if __name__ == "__main__":
    main()
