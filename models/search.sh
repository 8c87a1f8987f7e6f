#!/usr/bin/env bash
# The search behind the paper's four models (models/README.md, "The search"): 8-epoch runs on
# data/train (bash models/train.sh --data-only), judged on the validation recordings by
# criteria that do not depend on w: reconstruction RMSE against |a| (three-point stencil) and
# UKF distance from the positions.
#   bash models/search.sh            stage 1 (8 epochs), then its evaluation into search/eval
#   bash models/search.sh --full     stage 2 too: the 20-epoch PITA candidates, evaluated into
#                                    search/eval-full
#   bash models/search.sh --stage5   only stage 5: w1 = w2 of the PITA models at 40 epochs,
#                                    evaluated beside the shipped ae and action into search/eval-40
#   bash models/search.sh --stage6   only stage 6: all four at 80 epochs, then w1 = w2 of
#                                    pita-phy and pita-rec's lr there, evaluated on the unseen
#                                    recordings 91–93 into search/eval-80
#   bash models/search.sh --sliders  pita-smooth's slider runs of 2026-12-18 (the mixed codes'
#                                    reach, --mix-lerp), 90 epochs, evaluated on the unseen
#                                    recordings 91–93 (data/unseen, models/README.md) into
#                                    search/eval-sliders
# ~6 min per ae/action run and ~8 min per PITA run on one core of this 2-core machine (stage
# 1); ~12–20 min per 20-epoch run, two at a time (stage 2).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release
PITA=target/release/pita
OUT=${OUT:-search}
EPOCHS=8
STATE=0.165,1.33e-3,1,1e-3
run() {
  local name=$1; shift
  [[ -f $OUT/$name/card.json ]] && return
  RAYON_NUM_THREADS=1 "$PITA" train "$@" --data data/train --stride 50 --epochs $EPOCHS --out "$OUT/$name"
  rm -rf "$OUT/$name/checkpoint"
}
w() { echo "$1,$1,$1,$1,$1,$1"; }
if [[ "${1:-}" == "--sliders" ]]; then
  # pita-smooth's recipe with the mixed codes' reach and the pull toward the mix of the
  # decodes (models/README.md, "How far the mixed codes reach" and "Keeping the spread out
  # there"); ~45–75 min per run, two at a time on one core each.
  EPOCHS=90
  SMOOTH=(--variant pita-phy --basis spline --knot-spacing 10 --phys-diff staggered
    --phys-weights 1e-3,1e-3,1e-3,1e-3,1e-3,1e-3 --mix-physics 1 --lr 3e-4)
  run 90-reach0.35 "${SMOOTH[@]}" --mix-reach 0.35
  run 90-reach0.5 "${SMOOTH[@]}" --mix-reach 0.5
  run 90-reach0.35-lerp0.05 "${SMOOTH[@]}" --mix-reach 0.35 --mix-lerp 0.05
  run 90-reach0.35-lerp0.3 "${SMOOTH[@]}" --mix-reach 0.35 --mix-lerp 0.3
  run 90-reach0.35-lerp0.05-inside "${SMOOTH[@]}" --mix-reach 0.35 --mix-lerp 0.05 --mix-lerp-reach 0
  run 90-reach0.5-lerp0.05-inside "${SMOOTH[@]}" --mix-reach 0.5 --mix-lerp 0.05 --mix-lerp-reach 0
  for d in "$OUT"/90-*/; do
    "$PITA" eval --models "$d" --data data/unseen --train-data data/train --recordings 91,92,93 \
      --draws 1000 --out "$OUT/eval-sliders/$(basename "$d")"
  done
  exit 0
fi
if [[ "${1:-}" == "--stage6" ]]; then
  # Stage 6: the shipped recipes at 80 epochs (27–45 min per run, two at a time on one core
  # each), then pita-phy's w1 = w2 and pita-rec's lr at that budget.
  EPOCHS=80
  run 80-ae --variant ae --lr 3e-4
  run 80-action --variant action --lr 3e-4
  run 80-rec-w2e-3-lr6e-4 --variant pita-rec --lr 6e-4 --phys-weights 2e-3,2e-3,$STATE
  run 80-rec-w2e-3 --variant pita-rec --lr 3e-4 --phys-weights 2e-3,2e-3,$STATE
  for W in 3e-4 7e-4 1e-3; do run 80-phy-w$W-lr6e-4 --variant pita-phy --lr 6e-4 --phys-weights $W,$W,$STATE; done
  run 80-phy-w7e-4 --variant pita-phy --lr 3e-4 --phys-weights 7e-4,7e-4,$STATE
  for d in "$OUT"/80-*/; do
    "$PITA" eval --models "$d" --data data/unseen --recordings 91,92,93 --draws 0 \
      --out "$OUT/eval-80/$(basename "$d")"
  done
  exit 0
fi
if [[ "${1:-}" == "--stage5" ]]; then
  # Stage 5: the 40-epoch budget of the shipped models moves the front; w1 = w2 around the
  # stage-2 points (~18–20 min per run, two at a time on one core each).
  EPOCHS=40
  for W in 1e-3 2e-3 3e-3; do run 40-rec-w$W --variant pita-rec --lr 3e-4 --phys-weights $W,$W,$STATE; done
  for W in 1e-4 2e-4 3e-4; do run 40-phy-w$W --variant pita-phy --lr 3e-4 --phys-weights $W,$W,$STATE; done
  # Then the learning rate (stage 3 had found 6e-4 more physical at 20 epochs).
  run 40-rec-w2e-3-lr6e-4 --variant pita-rec --lr 6e-4 --phys-weights 2e-3,2e-3,$STATE
  for W in 2e-4 3e-4 5e-4; do run 40-phy-w$W-lr6e-4 --variant pita-phy --lr 6e-4 --phys-weights $W,$W,$STATE; done
  for d in "$OUT"/40-*/; do
    "$PITA" eval --models models/ae models/action "$d" --data data/train --recordings 1,13,23 --draws 0 \
      --out "$OUT/eval-40/$(basename "$d")"
  done
  exit 0
fi
run ae-lr3e-4     --variant ae --lr 3e-4
run ae-lr1e-3     --variant ae --lr 1e-3
run action-lr3e-4 --variant action --lr 3e-4
run action-lr1e-3 --variant action --lr 1e-3
run rec-w1e-4     --variant pita-rec --lr 3e-4 --phys-weights "$(w 1e-4)"
run rec-w1e-3     --variant pita-rec --lr 3e-4 --phys-weights "$(w 1e-3)"
run rec-w1e-2     --variant pita-rec --lr 3e-4 --phys-weights "$(w 1e-2)"
"$PITA" eval --models "$OUT"/ae-* "$OUT"/action-* "$OUT"/rec-* --data data/train --recordings 1,6,11,13,23,27 --draws 0 \
  --max-windows 800 --out "$OUT/eval"
[[ "${1:-}" == "--full" ]] || exit 0
# Stage 2: 20 epochs. Uniform w (all six terms) against w1 = w2 searched with w3..w6 at the
# first-batch calibration's values (STATE); pita-phy's fast ramp at 1e-2 collapses to a
# motionless output and at 1e-3 stalls (3.2 m validation RMSE), hence 3e-4.
EPOCHS=20
run full-rec-w1e-3      --variant pita-rec --lr 3e-4 --phys-weights "$(w 1e-3)"
run full-phy-w1e-3      --variant pita-phy --lr 3e-4 --phys-weights "$(w 1e-3)"
run full-phy-w3e-4      --variant pita-phy --lr 3e-4 --phys-weights "$(w 3e-4)"
run full-rec-cal-w1e-3  --variant pita-rec --lr 3e-4 --phys-weights 1e-3,1e-3,$STATE
run full-phy-cal-w3e-4  --variant pita-phy --lr 3e-4 --phys-weights 3e-4,3e-4,$STATE
mkdir -p "$OUT/full" && for d in "$OUT"/full-*/; do ln -sfn "../$(basename "$d")" "$OUT/full/$(basename "$d")"; done
"$PITA" eval --models "$OUT/full" --data data/train --recordings 1,6,11,13,23,27 --draws 0 \
  --max-windows 800 --out "$OUT/eval-full"
