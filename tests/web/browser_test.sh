#!/usr/bin/env bash
# The browser test: builds the web app (tests/web/build.sh), serves it on 127.0.0.1, loads
# it in headless Chromium (SwiftShader WebGL2: no GPU, no WebGPU) with a vehicle selected
# (?recording=0&track=14), and checks that
#   - the console says the app is ready: recording open, variant decoded and checked;
#   - the console shows no panic and no error from the app;
#   - the screenshot's scene area is not blank;
# then loads it again at ?recording=1, a recording the page fetches from sample/ (not in the
# module), and checks that it opens.
# Needs chromium (apt) and python3. Leaves dist/ and the log and screenshot in $WEB_OUT
# (default target/web-test).
set -euo pipefail
cd "$(dirname "$0")/../.."
DIST="${DIST:-dist}"
OUT="${WEB_OUT:-target/web-test}"
mkdir -p "$OUT"
OUT="$(cd "$OUT" && pwd)"

[ "${SKIP_BUILD:-0}" = 1 ] || bash tests/web/build.sh "$DIST"
CHROMIUM="$(command -v chromium || command -v chromium-browser || true)"
[ -n "$CHROMIUM" ] || { echo "chromium not found (apt install chromium)"; exit 1; }

PORT=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
python3 -m http.server "$PORT" --bind 127.0.0.1 --directory "$DIST" >"$OUT/server.log" 2>&1 &
SERVER=$!
PROFILE=$(mktemp -d)
trap 'kill $SERVER 2>/dev/null || true; rm -rf "$PROFILE"' EXIT
for _ in $(seq 50); do
    python3 -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:$PORT/')" 2>/dev/null && break
    sleep 0.1
done

# load QUERY SHOT LOG: the page with ?QUERY in headless Chromium, its screenshot and log.
load() {
    local url="http://127.0.0.1:$PORT/index.html?$1"
    rm -f "$2"
    echo "loading $url in headless Chromium"
    timeout "${BROWSER_TIMEOUT:-240}" "$CHROMIUM" --headless --no-sandbox \
        --use-angle=swiftshader --enable-unsafe-swiftshader \
        --disable-background-networking --disable-component-update --disable-sync \
        --no-first-run --user-data-dir="$PROFILE" \
        --enable-logging=stderr --v=0 \
        --window-size=1500,920 --virtual-time-budget="${VIRTUAL_TIME_MS:-60000}" \
        --screenshot="$2" "$url" >"$3" 2>&1 || {
        echo "chromium failed (exit $?); its log:"; tail -40 "$3"; exit 1; }
}

start=$(date +%s.%N)
load "recording=0&track=14" "$OUT/screenshot.png" "$OUT/chromium.log"
end=$(date +%s.%N)
awk -v a="$start" -v b="$end" 'BEGIN { printf "chromium ran %.1f s\n", b - a }'

grep -a 'CONSOLE' "$OUT/chromium.log" | sed 's/^.*CONSOLE[^"]*//' | head -40 || true
fail=0
if grep -aqi 'panicked\|RuntimeError\|could not start' "$OUT/chromium.log"; then
    echo "FAIL: the console shows a panic or an error:"
    grep -ai -m5 'panicked\|RuntimeError\|could not start' "$OUT/chromium.log"
    fail=1
fi
if ! grep -aq 'PITA Studio ready: bundled sample, recording 00 (.* tracks), model pita-smooth, track 14 decoded' "$OUT/chromium.log"; then
    echo "FAIL: the console never said the app was ready with track 14 decoded"
    fail=1
fi
[ -s "$OUT/screenshot.png" ] || { echo "FAIL: no screenshot"; exit 1; }
python3 tests/web/check_screenshot.py "$OUT/screenshot.png" || fail=1

# Recording 01 is fetched, not compiled in: it must open all the same.
load "recording=1" "$OUT/screenshot-01.png" "$OUT/chromium-01.log"
if grep -aqi 'panicked\|RuntimeError\|could not start' "$OUT/chromium-01.log"; then
    echo "FAIL: the console shows a panic or an error at recording 01:"
    grep -ai -m5 'panicked\|RuntimeError\|could not start' "$OUT/chromium-01.log"
    fail=1
fi
if ! grep -aq 'PITA Studio ready: bundled sample, recording 01 (.* tracks), model pita-smooth' "$OUT/chromium-01.log"; then
    echo "FAIL: the console never said recording 01 (fetched from sample/) was open:"
    grep -a 'CONSOLE' "$OUT/chromium-01.log" | sed 's/^.*CONSOLE[^"]*//' | tail -5 || true
    fail=1
fi
grep -a 'PITA Studio ready' "$OUT/chromium-01.log" | sed 's/^.*CONSOLE[^"]*//' || true
[ "$fail" = 0 ] && echo "browser test passed: screenshots $OUT/screenshot.png, $OUT/screenshot-01.png"
exit "$fail"
