#!/usr/bin/env bash
# Builds PITA Studio for the browser into dist/ (not committed): the app compiled to
# wasm32-unknown-unknown, wasm-bindgen's JavaScript glue, and assets/web/index.html.
# Needs `rustup target add wasm32-unknown-unknown` and wasm-bindgen-cli at the version in
# Cargo.lock (installed here when missing; ≈ 6 min; without --locked, see README).
# Prints the module's size, raw and gzip-compressed.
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
wasm-bindgen --target web --no-typescript --out-dir "$OUT" --out-name pita \
    "$TARGET_DIR/wasm32-unknown-unknown/release/pita.wasm"
cp assets/web/index.html "$OUT/index.html"

raw=$(stat -c %s "$OUT/pita_bg.wasm")
gz=$(gzip -9 -c "$OUT/pita_bg.wasm" | wc -c)
js=$(stat -c %s "$OUT/pita.js")
awk -v r="$raw" -v g="$gz" -v j="$js" -v o="$OUT" 'BEGIN {
    printf "%s/pita_bg.wasm: %.1f MB raw, %.1f MB gzip (sample and model included); pita.js %.0f kB\n",
        o, r / 1e6, g / 1e6, j / 1e3 }'
