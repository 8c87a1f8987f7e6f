#!/usr/bin/env python3
"""Training curves of the bundled models as an SVG (no dependencies).

Reads models/*/train.log (the per-epoch lines `pita train` prints) and draws the
validation L_rec (m² per window, log scale) per epoch for every model.
Run from the repository root:  python3 models/plot_training.py [docs/training-curves.svg]
"""
import math
import re
import sys
from pathlib import Path

LINE = re.compile(r"epoch\s+(\d+)/(\d+): train \S+ \(rec ([\d.]+) m²(?:, mix-lerp [\d.]+ m²)?\), validation \S+ \(rec ([\d.]+) m²\)")
COLORS = {"ae": "#1f77b4", "action": "#ff7f0e", "pita-rec": "#2ca02c", "pita-phy": "#d62728"}


def main():
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "docs/training-curves.svg")
    curves = {}
    for name in COLORS:
        log = Path("models") / name / "train.log"
        if log.is_file():
            pts = [(int(m[1]), float(m[3]), float(m[4])) for m in LINE.finditer(log.read_text())]
            if pts:
                curves[name] = pts
    if not curves:
        sys.exit("no models/*/train.log with epoch lines")
    W, H, L, R, T, B = 720, 420, 70, 150, 30, 50
    emax = max(p[0] for c in curves.values() for p in c)
    vals = [v for c in curves.values() for p in c for v in p[1:]]
    lo, hi = math.floor(math.log10(min(vals))), math.ceil(math.log10(max(vals)))
    X = lambda e: L + (e - 1) / max(emax - 1, 1) * (W - L - R)
    Y = lambda v: T + (hi - math.log10(v)) / (hi - lo) * (H - T - B)
    s = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="12">',
         f'<rect width="{W}" height="{H}" fill="white"/>',
         f'<text x="{W / 2}" y="18" text-anchor="middle" font-size="14">Validation L_rec per epoch (solid) and training (dashed)</text>']
    for d in range(lo, hi + 1):
        y = Y(10 ** d)
        s.append(f'<line x1="{L}" x2="{W - R}" y1="{y}" y2="{y}" stroke="#ddd"/>')
        s.append(f'<text x="{L - 6}" y="{y + 4}" text-anchor="end">1e{d}</text>')
    for e in range(0, emax + 1, 5):
        if e >= 1:
            x = X(e)
            s.append(f'<text x="{x}" y="{H - B + 16}" text-anchor="middle">{e}</text>')
    s.append(f'<text x="{(L + W - R) / 2}" y="{H - 10}" text-anchor="middle">epoch</text>')
    s.append(f'<text x="16" y="{H / 2}" transform="rotate(-90 16 {H / 2})" text-anchor="middle">m² per window (sum over 350 steps)</text>')
    s.append(f'<rect x="{L}" y="{T}" width="{W - L - R}" height="{H - T - B}" fill="none" stroke="black"/>')
    for i, (name, pts) in enumerate(curves.items()):
        c = COLORS[name]
        val = " ".join(f"{X(e):.1f},{Y(v):.1f}" for e, _, v in pts)
        tr = " ".join(f"{X(e):.1f},{Y(t):.1f}" for e, t, _ in pts)
        s.append(f'<polyline points="{val}" fill="none" stroke="{c}" stroke-width="2"/>')
        s.append(f'<polyline points="{tr}" fill="none" stroke="{c}" stroke-width="1" stroke-dasharray="4 3"/>')
        y = T + 20 + 22 * i
        s.append(f'<line x1="{W - R + 12}" x2="{W - R + 36}" y1="{y}" y2="{y}" stroke="{c}" stroke-width="2"/>')
        s.append(f'<text x="{W - R + 42}" y="{y + 4}">{name} {pts[-1][2]:.0f} m²</text>')
    s.append("</svg>")
    tmp = out.with_suffix(".svg.tmp")
    tmp.write_text("\n".join(s) + "\n")
    tmp.replace(out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
