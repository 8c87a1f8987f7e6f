#!/usr/bin/env python3
"""Writes the bad-input corpus of tests/bad_inputs.rs from assets/sample (run from the
repository root; the output is committed, so this only documents how each case was made).

round/base/      a valid two-track rounD recording 00 (tracks 2 and 5 of the sample's 00)
round/<case>/    the base with one defect a user's file really has; `cases.tsv` says what
                 each must give (an error naming file, line and field, or a tolerance)
limits/<case>.json, scenario/<case>.json, card/<case>.json: the same for the other inputs
"""
import json
import os
import shutil

S = "assets/sample"
OUT = "tests/bad-inputs"
KEEP = {2, 5}


def read(name):
    return open(os.path.join(S, name), "rb").read()


tracks = read("00_tracks.csv").split(b"\n")
header, rows = tracks[0], [r for r in tracks[1:] if r and int(r.split(b",")[1]) in KEEP]
meta = read("00_tracksMeta.csv").split(b"\n")
mheader, mrows = meta[0], [r for r in meta[1:] if r and int(r.split(b",")[1]) in KEEP]
rec = read("00_recordingMeta.csv")
base = {
    "00_tracks.csv": b"\n".join([header] + rows) + b"\n",
    "00_tracksMeta.csv": b"\n".join([mheader] + mrows) + b"\n",
    "00_recordingMeta.csv": rec,
}


def write_case(name, files):
    d = os.path.join(OUT, "round", name)
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    for f, b in files.items():
        if b is not None:
            open(os.path.join(d, f), "wb").write(b)


def case(name, **changes):
    files = dict(base)
    files.update({k.replace("__", "."): v for k, v in changes.items()})
    write_case(name, files)


def lines(b):
    return b.split(b"\n")


def set_field(text, line, column, value):
    ls = lines(text)
    cols = ls[0].split(b",")
    i = cols.index(column.encode())
    f = ls[line - 1].split(b",")
    f[i] = value
    ls[line - 1] = b",".join(f)
    return b"\n".join(ls)


def drop_column(text, column):
    ls = lines(text)
    i = ls[0].split(b",").index(column.encode())
    return b"\n".join(b",".join(c for j, c in enumerate(l.split(b",")) if j != i) if l else l for l in ls)


T, M, R = "00_tracks.csv", "00_tracksMeta.csv", "00_recordingMeta.csv"
write_case("base", base)
case("truncated", **{"00_tracks__csv": base[T][: len(base[T]) // 2 + 7]})
case("wrong_delimiter", **{"00_tracks__csv": base[T].replace(b",", b";")})
case("bom", **{k.replace(".", "__"): b"\xef\xbb\xbf" + v for k, v in base.items()})
case("crlf", **{k.replace(".", "__"): v.replace(b"\n", b"\r\n") for k, v in base.items()})
case("missing_column", **{"00_tracks__csv": drop_column(base[T], "xVelocity")})
case("renamed_column", **{"00_tracks__csv": base[T].replace(b"xCenter", b"x_center", 1)})
case("extra_columns", **{"00_tracks__csv": b"\n".join(
    l + (b",note" if i == 0 else b",ok") if l else l for i, l in enumerate(lines(base[T])))})
case("empty_tracks", **{"00_tracks__csv": b""})
case("header_only", **{"00_tracks__csv": lines(base[T])[0] + b"\n"})
case("nan", **{"00_tracks__csv": set_field(base[T], 5, "xCenter", b"NaN")})
case("inf", **{"00_tracks__csv": set_field(base[T], 6, "yVelocity", b"inf")})
case("huge_value", **{"00_tracks__csv": set_field(base[T], 7, "xCenter", b"1e300")})
case("negative_size", **{"00_tracksMeta__csv": set_field(base[M], 2, "width", b"-1.8")})
case("duplicate_track_id", **{"00_tracksMeta__csv": base[M] + lines(base[M])[1] + b"\n"})
ls = lines(base[T])
case("frame_gap", **{"00_tracks__csv": b"\n".join(ls[:10] + ls[11:])})
case("non_utf8", **{"00_tracksMeta__csv": base[M].replace(b"car", b"c\xffr", 1)})
case("missing_file", **{"00_tracksMeta__csv": None})
case("zero_frame_rate", **{"00_recordingMeta__csv": set_field(base[R], 2, "frameRate", b"0")})
case("negative_frame", **{"00_tracks__csv": set_field(base[T], 2, "frame", b"-1")})
case("frame_rate_30", **{"00_recordingMeta__csv": set_field(base[R], 2, "frameRate", b"30")})

# Vehicle profiles (--limits).
os.makedirs(os.path.join(OUT, "limits"), exist_ok=True)
limits = {
    "truncated": b'{"car": {"speed": {"aggressive": 13.',
    "unknown_class": b'{"spaceship": {"speed": {"aggressive": 13.9}}}',
    "unknown_field": b'{"car": {"warp": {"aggressive": 3.0}}}',
    "negative": b'{"car": {"speed": {"aggressive": -5}}}',
    "aggressive_above_infeasible": b'{"car": {"speed": {"aggressive": 60, "infeasible": 50}}}',
    "huge": b'{"car": {"speed": {"infeasible": 1e999}}}',
    "string_value": b'{"car": {"speed": {"aggressive": "fast"}}}',
    "not_json": b"speed_max = 30\n",
    "non_utf8": b'{"car": {"speed": {"aggressive": 13.9}}} \xff',
    "empty": b"",
}
for k, v in limits.items():
    open(os.path.join(OUT, "limits", k + ".json"), "wb").write(v)

# Model cards (card.json beside the bundled pita-phy weights, assembled by the test).
os.makedirs(os.path.join(OUT, "card"), exist_ok=True)
card = json.load(open("models/pita-phy/card.json"))
text = json.dumps(card, indent=2).encode()
cards = {
    "truncated": text[: len(text) // 3],
    "wrong_format": text.replace(b"pita-model-card/1", b"pita-model-card/9"),
    "parameters_mismatch": json.dumps({**card, "parameters": card["parameters"] + 1}).encode(),
    "huge_widths": json.dumps({**card, "config": {**card["config"], "encoder_widths": [4294967295] * 11}}).encode(),
    "negative_t": json.dumps({**card, "config": {**card["config"], "t": -350}}).encode(),
    "bom": b"\xef\xbb\xbf" + text,
    "empty": b"",
}
for k, v in cards.items():
    open(os.path.join(OUT, "card", k + ".json"), "wb").write(v)

# Scenario JSON (the library's reader; the fuzz target covers arbitrary bytes).
os.makedirs(os.path.join(OUT, "scenario"), exist_ok=True)
sc = json.load(open("fuzz/corpus/scenario_json/scenario_mini.json"))
st = json.dumps(sc).encode()
scen = {
    "truncated": st[: len(st) // 2],
    "wrong_format": st.replace(b"pita-scenario/1", b"pita-scenario/7"),
    "window_backwards": json.dumps({**sc, "window": {"first": sc["window"]["last"], "last": sc["window"]["first"]}}).encode(),
    "window_overflow": json.dumps({**sc, "window": {"first": 4294967295, "last": 4294967295}}).encode(),
    "missing_ego": json.dumps({k: v for k, v in sc.items() if k != "ego"}).encode(),
    "other_outside_window": json.dumps({**sc, "others": [{**sc["others"][0], "states": [{**sc["others"][0]["states"][0], "frame": sc["window"]["first"] - 1}] + sc["others"][0]["states"][1:]}]}).encode(),
    "non_utf8": st.replace(b"car", b"c\xffr", 1),
    "empty": b"",
}
for k, v in scen.items():
    open(os.path.join(OUT, "scenario", k + ".json"), "wb").write(v)
print("corpus written to", OUT)
