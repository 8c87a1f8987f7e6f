#!/usr/bin/env bash
# Every performance figure of the project in one run on one machine, with the peers beside
# them: writes each tool's raw output to $OUT (default report/benchmarks/) and prints a
# summary; docs/benchmarks.md is written from such a run. Needs: a release build (made
# here), python3 with pandas, numpy, filterpy and torch (pip), chromium for the browser rows.
#   bash benches/report.sh
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-report/benchmarks}
mkdir -p "$OUT"
PITA=target/release/pita
log() { echo; echo "=== $* ($(date +%T))"; }

log "machine"
{ uname -srm; lscpu | grep -E "Model name|^CPU\(s\)"; free -g | head -2; rustc --version;
  python3 -c "import pandas, numpy, filterpy, torch; print('pandas', pandas.__version__, 'numpy', numpy.__version__, 'filterpy', filterpy.__version__, 'torch', torch.__version__)"; } | tee "$OUT/machine.txt"

log "release build"
cargo build --release 2>&1 | tail -1

log "synthesize 60 minutes at Neuweiler (2 500 veh/h)"
/usr/bin/time -v "$PITA" synth --location 0 --minutes 60 --flow 2500 --seed 1 --out bench-data --force \
    2>&1 | grep -E "wrote|Elapsed|Maximum resident" | tee "$OUT/synth.txt"

log "load: pita (criterion) vs pandas"
PITA_BENCH_DATA=bench-data cargo bench --bench load 2>&1 | grep -E "time:|thrpt:|^load" | tee "$OUT/load_pita.txt"
python3 benches/load_pandas.py bench-data 0 | tee "$OUT/load_pandas.txt"
/usr/bin/time -v "$PITA" info bench-data 2>&1 | grep -E "Elapsed|Maximum resident" | tee "$OUT/load_rss.txt"

log "training and decode: pita (burn) vs PyTorch"
OUT="$OUT/train" bash benches/compare_train.sh 2>&1 | tail -8 | tee "$OUT/train.txt"

log "UKF + RTS: pita vs filterpy"
cargo bench --bench ukf 2>&1 | grep -E "time:|^ukf" | tee "$OUT/ukf_pita.txt"
python3 benches/ukf_filterpy.py | tee "$OUT/ukf_filterpy.txt"

log "physics check"
cargo bench --bench check 2>&1 | grep -E "time:|thrpt:|^check" | tee "$OUT/check.txt"

log "edge-case mining"
cargo bench --bench project 2>&1 | grep -vE "^\s*$|Gnuplot|Warming|Collecting|Analyzing|Benchmarking" | tail -12 | tee "$OUT/project_bench.txt"
cargo bench --bench mine 2>&1 | grep -vE "^\s*$|Gnuplot|Warming|Collecting|Analyzing|Benchmarking" | tail -20 | tee "$OUT/mine_bench.txt"
rm -rf "$OUT/mined"
/usr/bin/time -v "$PITA" mine --data assets/sample --model pita-phy --target collision --budget 10000 --out "$OUT/mined" \
    2>&1 | grep -E "candidates on|Elapsed|Maximum resident" | tee "$OUT/mine.txt"

log "one slider edit (decode + check), desktop"
"$PITA" generate --data assets/sample --recording 0 --track 14 --model pita-phy --slider 1=1.5 \
    --format json --out "$OUT/gen.json" --force 2>&1 | tee "$OUT/generate.txt"

log "evaluation (pita eval, 2 000 windows × 4 models)"
[ -d data/train ] || bash models/train.sh --data-only
/usr/bin/time -v "$PITA" eval --models models --data data/train --out "$OUT/eval" --max-windows 2000 \
    2>&1 | grep -E "windows|Elapsed|Maximum resident" | tail -4 | tee "$OUT/eval.txt"

log "training memory (paper-size pita-phy, one epoch)"
rm -rf "$OUT/train-run"
/usr/bin/time -v "$PITA" train --variant pita-phy --data data/train --epochs 1 --stride 50 --out "$OUT/train-run" \
    2>&1 | grep -E "epoch|Elapsed|Maximum resident" | tail -3 | tee "$OUT/train_rss.txt"

log "browser: module size and in-browser edits"
if command -v chromium >/dev/null 2>&1; then
    bash tests/web/build.sh 2>&1 | tail -1 | tee "$OUT/web_size.txt"
    bash tests/web/bench.sh 200 | tee "$OUT/web_bench.txt"
fi
log "done: raw outputs in $OUT"
