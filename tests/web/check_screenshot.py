#!/usr/bin/env python3
"""Checks a screenshot of PITA Studio in the browser: the scene area (the central panel,
between the side panels and above the timeline) is not blank.

Reads 8-bit RGB/RGBA PNGs (what Chromium writes) with the standard library only. Exits 1
with the reason when the region is uniform. Usage: check_screenshot.py shot.png
"""
import struct
import sys
import zlib


def read_png(path):
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        sys.exit(f"{path}: not a PNG")
    pos, idat, w = 8, b"", None
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos : pos + 4])
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + n]
        pos += 12 + n
        if kind == b"IHDR":
            w, h, depth, color, _, _, interlace = struct.unpack(">IIBBBBB", body)
            if depth != 8 or color not in (2, 6) or interlace:
                sys.exit(f"{path}: unsupported PNG (depth {depth}, colour {color})")
            bpp = 3 if color == 2 else 4
        elif kind == b"IDAT":
            idat += body
    raw = zlib.decompress(idat)
    stride = w * bpp
    rows, prev = [], bytearray(stride)
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1 : (y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pr = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pr) & 255
        rows.append(bytes(line))
        prev = line
    return w, h, bpp, rows


def main():
    path = sys.argv[1]
    w, h, bpp, rows = read_png(path)
    # The scene: the middle of the window, clear of the side panels and the timeline.
    x0, x1, y0, y1 = int(w * 0.30), int(w * 0.65), int(h * 0.12), int(h * 0.55)
    colours, dark = set(), 0
    for y in range(y0, y1, 2):
        row = rows[y]
        for x in range(x0, x1, 2):
            px = row[x * bpp : x * bpp + 3]
            colours.add(px)
            dark += sum(px) < 30
    n = ((y1 - y0 + 1) // 2) * ((x1 - x0 + 1) // 2)
    print(f"{path}: {w}x{h}; scene region {x1 - x0}x{y1 - y0}: {len(colours)} colours, "
          f"{100 * dark / n:.0f} % near-black")
    if len(colours) < 50:
        sys.exit(f"{path}: the scene area is blank ({len(colours)} colours)")


main()
