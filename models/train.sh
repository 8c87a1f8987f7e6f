#!/usr/bin/env bash
# Rebuilds the four bundled models from scratch: synthesizes the training data (12
# recordings, 4 × 15 min per rounD location), then trains ae, action, pita-rec, pita-phy
# with the same settings. About 35 min per model on 2 cores with --features x86-v4.
#   bash models/train.sh            (writes data/train and models/{ae,action,pita-rec,pita-phy})
#   bash models/train.sh --data-only   (only data/train, e.g. for `pita eval`)
set -euo pipefail
cd "$(dirname "$0")/.."
FEATURES=${FEATURES:-}   # e.g. FEATURES=x86-v4 on AVX-512 machines
cargo build --release ${FEATURES:+--features $FEATURES}
PITA=target/release/pita
for l in 0 1 2; do
  for s in 1 2 3 4; do
    "$PITA" synth --location $l --minutes 15 --seed $s --recording-id $((l * 10 + s)) --out data/train --force
  done
done
[[ "${1:-}" == "--data-only" ]] && exit 0
for v in ae action pita-rec pita-phy; do
  "$PITA" train --variant $v --data data/train --stride 50 --epochs 40 --out models/$v
  rm -rf models/$v/checkpoint   # f32 weights + AdamW state: for --resume, not for shipping
done
