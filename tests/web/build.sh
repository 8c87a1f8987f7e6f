#!/usr/bin/env bash
# Builds PITA Studio for the browser into dist/ (not committed): the app compiled to
# wasm32-unknown-unknown (with the model and sample recording 00 packed in by build.rs),
# wasm-bindgen's JavaScript glue, assets/web/index.html, and sample/ with the recordings the
# page fetches when they are opened (01, 02).
# Needs `rustup target add wasm32-unknown-unknown` and wasm-bindgen-cli at the version in
# Cargo.lock (installed here when missing; ≈ 6 min; without --locked, see README).
# Prints the sizes, raw and gzip-compressed: what the page loads before its first decode
# (module, JS, page), and what it fetches later.
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT="${1:-dist}"
TARGET_DIR="${CARGO_TARGET_DIR:-target}"

want=$(grep -A1 '^name = "wasm-bindgen"$' Cargo.lock | sed -n 's/^version = "\(.*\)"/\1/p')
have=$(wasm-bindgen --version 2>/dev/null | awk '{print $2}' || true)
if [ "$have" != "$want" ]; then
    echo "installing wasm-bindgen-cli $want (found: ${have:-none})"
    cargo install wasm-bindgen-cli --version "$want"
fi
rustup target add wasm32-unknown-unknown >/dev/null 2>&1 || true

cargo build --release --target wasm32-unknown-unknown --bin pita
mkdir -p "$OUT"
# The name section only names functions in a panic's stack trace (the message stays).
wasm-bindgen --target web --no-typescript --remove-name-section --remove-producers-section \
    --out-dir "$OUT" --out-name pita \
    "$TARGET_DIR/wasm32-unknown-unknown/release/pita.wasm"
cp assets/web/index.html "$OUT/index.html"
mkdir -p "$OUT/sample"
for id in 01 02; do
    cp "assets/sample/${id}_tracks.csv" "assets/sample/${id}_background.png" "$OUT/sample/"
done

gz() { gzip -9 -c "$@" | wc -c; }
first=$(( $(gz "$OUT/pita_bg.wasm") + $(gz "$OUT/pita.js") + $(gz "$OUT/index.html") ))
wasm_raw=$(stat -c %s "$OUT/pita_bg.wasm")
wasm_gz=$(gz "$OUT/pita_bg.wasm")
later=0
for f in "$OUT"/sample/*; do later=$(( later + $(gz "$f") )); done
awk -v r="$wasm_raw" -v g="$wasm_gz" -v f="$first" -v l="$later" -v o="$OUT" 'BEGIN {
    printf "%s/pita_bg.wasm: %.1f MB raw, %.1f MB gzip (model and recording 00 included)\n", o, r / 1e6, g / 1e6
    printf "before the first decode (module, pita.js, index.html): %.2f MB gzip\n", f / 1e6
    printf "fetched when recordings 01, 02 are opened (%s/sample): %.2f MB gzip\n", o, l / 1e6 }'
