#!/usr/bin/env bash
# Times the browser app in real time (no virtual time): loads dist/ in headless Chromium with
# ?recording=0&track=14&bench=N and prints what the app logs: seconds from start to ready,
# the median decode and check time of N slider edits, and the slowest edits. With INTENT=R
# also R rounds of benches/intent.rs's attribute and path drags (?bench-intent=R: tick, drag
# update, converged on release). Build first (tests/web/build.sh).
set -euo pipefail
cd "$(dirname "$0")/../.."
DIST="${DIST:-dist}"
N="${1:-200}"
INTENT="${INTENT:-0}"
QUERY="recording=0&track=14&bench=$N"
DONE='bench: drag budget, slowest'
WAIT=240
if [ "$INTENT" -gt 0 ]; then
    QUERY="$QUERY&bench-intent=$INTENT"
    DONE='bench: intent done'
    WAIT=1200
fi
PORT=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
python3 -m http.server "$PORT" --bind 127.0.0.1 --directory "$DIST" >/dev/null 2>&1 &
SERVER=$!
PROFILE=$(mktemp -d)
LOG=$(mktemp)
trap 'kill $SERVER 2>/dev/null || true; rm -rf "$PROFILE" "$LOG"' EXIT
sleep 1
# Headless Chromium without --screenshot runs until stopped: stop it when the bench line
# appears (or after WAIT half-seconds).
chromium --headless --no-sandbox --use-angle=swiftshader --enable-unsafe-swiftshader \
    --disable-background-networking --disable-component-update --disable-sync \
    --no-first-run --user-data-dir="$PROFILE" --enable-logging=stderr --v=0 \
    --window-size=1500,920 "http://127.0.0.1:$PORT/index.html?$QUERY" \
    >"$LOG" 2>&1 &
CHROME=$!
for _ in $(seq "$WAIT"); do
    grep -aq "$DONE\\|bench: no vehicle\\|bench: intent edits failed\\|panicked" "$LOG" && break
    sleep 0.5
done
kill "$CHROME" 2>/dev/null || true
wait "$CHROME" 2>/dev/null || true
grep -a 'PITA Studio ready\|bench: \|panicked' "$LOG" | sed 's/^.*CONSOLE[^"]*"//; s/", source.*$//'
