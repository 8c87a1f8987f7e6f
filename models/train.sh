#!/usr/bin/env bash
# Rebuilds the bundled models from scratch.
#   bash models/train.sh               data + all six models
#   bash models/train.sh --data-only   only the data (e.g. for `pita eval`)
#   bash models/train.sh pita-smooth   data + the one model named
# Data: 24 recordings, 8 × 15 min per rounD location (ids 1–8 Neuweiler, 11–18
# Kackertstrasse, 21–28 Thiergarten, seeds 1–8), 6 h as in the paper, into data/train: 28 241
# training and 7 918 validation windows (stride 50; validation recordings 1, 6, 11, 13, 23, 27).
# All six models train on it. The paper's four: their own learning rate and w1..w6 from the
# search in models/search.sh (models/README.md, "The search").
# Times on this 2-core machine (portable build, RAYON_NUM_THREADS=1, two at a time): ~25 min
# for ae and action, ~30 min for pita-rec and pita-phy (40 epochs); pita-smooth ~60 min
# (90 epochs). Each model's train.log is the per-epoch lines of its run.
set -euo pipefail
cd "$(dirname "$0")/.."
FEATURES=${FEATURES:-}   # e.g. FEATURES=x86-v4 on AVX-512 machines
cargo build --release ${FEATURES:+--features $FEATURES}
PITA=target/release/pita
for l in 0 1 2; do
  for s in 1 2 3 4 5 6 7 8; do
    "$PITA" synth --location $l --minutes 15 --seed $s --recording-id $((l * 10 + s)) --out data/train --force
  done
done
[[ "${1:-}" == "--data-only" ]] && exit 0
want() { [[ $# -eq 0 || " $* " == *" $NAME "* ]]; }
# The paper's four: raw output, central differences (the paper's networks and losses). lr
# 3e-4 for ae and action (the better of 3e-4 and 1e-3 in the search), 6e-4 for the PITA
# models (stage 5: at 40 epochs it reconstructs as well as 3e-4 and is more physical). PITA:
# the position residuals' w1 = w2 from the search (models/README.md, "The search", stage 5):
# 2e-3 for pita-rec (slow physics ramp, the paper's λ, γ: the smallest w tried that trades
# reconstruction for physics against ae; 1e-3 reconstructs as well as ae) and 3e-4 for
# pita-phy (fast ramp: the largest w tried that still reconstructs clearly better than
# action); w3..w6 the values the first-batch calibration gave the previous models (θ̇ 0.165,
# v̇ 1.33e-3, ‖κ‖² 1, ‖a‖² 1e-3).
STATE=0.165,1.33e-3,1,1e-3
for NAME in ae action pita-rec pita-phy; do
  want "$@" || continue
  case $NAME in
    pita-rec) EXTRA=(--lr 6e-4 --phys-weights 2e-3,2e-3,$STATE) ;;
    pita-phy) EXTRA=(--lr 6e-4 --phys-weights 3e-4,3e-4,$STATE) ;;
    *) EXTRA=(--lr 3e-4) ;;
  esac
  "$PITA" train --variant $NAME "${EXTRA[@]}" --data data/train --stride 50 --epochs 40 --out models/$NAME 2>&1 | tee models/$NAME.out
  grep -a '^epoch' models/$NAME.out > models/$NAME/train.log && rm models/$NAME.out
  rm -rf models/$NAME/checkpoint   # f32 weights + AdamW state: for --resume, not for shipping
done
NAME=pita-smooth
if want "$@"; then
  # The product's model: PITA (pita-phy's λ and γ) with the spline output head (knots every
  # 10 frames), staggered differences, w1..w6 = 1e-3, the physics loss on mixed codes too
  # (--mix-physics 1), lr 3e-4; see models/README.md.
  "$PITA" train --variant pita-phy --basis spline --knot-spacing 10 --phys-diff staggered \
    --phys-weights 1e-3,1e-3,1e-3,1e-3,1e-3,1e-3 --mix-physics 1 --lr 3e-4 \
    --data data/train --stride 50 --epochs 90 --out models/pita-smooth 2>&1 | tee models/pita-smooth.out
  grep -a '^epoch' models/pita-smooth.out > models/pita-smooth/train.log && rm models/pita-smooth.out
  rm -rf models/pita-smooth/checkpoint
fi
NAME=pita-smooth-mix
if want "$@"; then
  # Its ablation: w1..w4 = 1e-2 and the physics loss on mixed codes (smoother slider moves).
  "$PITA" train --variant pita-phy --basis spline --knot-spacing 10 --phys-diff staggered \
    --phys-weights 1e-2,1e-2,1e-2,1e-2,1e-3,1e-3 --mix-physics 1 --lr 3e-4 \
    --data data/train --stride 50 --epochs 60 --out models/pita-smooth-mix 2>&1 | tee models/pita-smooth-mix.out
  grep -a '^epoch' models/pita-smooth-mix.out > models/pita-smooth-mix/train.log && rm models/pita-smooth-mix.out
  rm -rf models/pita-smooth-mix/checkpoint
fi
