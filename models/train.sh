#!/usr/bin/env bash
# Rebuilds the bundled models from scratch.
#   bash models/train.sh               data + all six models
#   bash models/train.sh --data-only   only the data (e.g. for `pita eval`)
#   bash models/train.sh pita-smooth   data + the one model named
# Data: 24 recordings, 8 × 15 min per rounD location (ids 1–8 Neuweiler, 11–18
# Kackertstrasse, 21–28 Thiergarten, seeds 1–8), 6 h as in the paper, into data/train. The
# four paper models were trained on 12 recordings of seeds 1–4 (3 h; data/train-3h below,
# with today's synthesizer: it has gained pedestrians and cyclists since).
# Times on this 2-core machine: ~35–45 min per paper model (40 epochs, 14 661 windows,
# x86-v4 build, three at a time); pita-smooth ~60 min alone (90 epochs, 28 241 windows,
# portable build, RAYON_NUM_THREADS=1 beside other work).
set -euo pipefail
cd "$(dirname "$0")/.."
FEATURES=${FEATURES:-}   # e.g. FEATURES=x86-v4 on AVX-512 machines
cargo build --release ${FEATURES:+--features $FEATURES}
PITA=target/release/pita
for l in 0 1 2; do
  for s in 1 2 3 4 5 6 7 8; do
    "$PITA" synth --location $l --minutes 15 --seed $s --recording-id $((l * 10 + s)) --out data/train --force
    if (( s <= 4 )); then
      "$PITA" synth --location $l --minutes 15 --seed $s --recording-id $((l * 10 + s)) --out data/train-3h --force
    fi
  done
done
[[ "${1:-}" == "--data-only" ]] && exit 0
want() { [[ $# -eq 0 || " $* " == *" $NAME "* ]]; }
for NAME in ae action pita-rec pita-phy; do
  want "$@" || continue
  "$PITA" train --variant $NAME --data data/train-3h --stride 50 --epochs 40 --out models/$NAME
  rm -rf models/$NAME/checkpoint   # f32 weights + AdamW state: for --resume, not for shipping
done
NAME=pita-smooth
if want "$@"; then
  # The product's model: PITA (pita-phy's λ and γ) with the spline output head (knots every
  # 10 frames), staggered differences, w1..w6 = 1e-3, lr 3e-4; see models/README.md.
  "$PITA" train --variant pita-phy --basis spline --knot-spacing 10 --phys-diff staggered \
    --phys-weights 1e-3,1e-3,1e-3,1e-3,1e-3,1e-3 --lr 3e-4 \
    --data data/train --stride 50 --epochs 90 --out models/pita-smooth
  rm -rf models/pita-smooth/checkpoint
fi
NAME=pita-smooth-mix
if want "$@"; then
  # Its ablation: w1..w4 = 1e-2 and the physics loss on mixed codes (smoother slider moves).
  "$PITA" train --variant pita-phy --basis spline --knot-spacing 10 --phys-diff staggered \
    --phys-weights 1e-2,1e-2,1e-2,1e-2,1e-3,1e-3 --mix-physics 1 --lr 3e-4 \
    --data data/train --stride 50 --epochs 60 --out models/pita-smooth-mix
  rm -rf models/pita-smooth-mix/checkpoint
fi
