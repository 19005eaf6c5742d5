#!/usr/bin/env bash
# What the live web view costs `mecha10 dev`: the CPU time of the `mecha10 dev` process (the
# supervisor, the bus router and the web view's server) over a window, in the template's
# `simulation` mode (the simulator at 100 Hz with its 30 Hz camera, 50 Hz odometry and 10 Hz
# lidar, and the behavior executor), with no page open and then with one page open in
# headless Chromium. Chromium's own CPU is not counted: it is the browser's, not the robot's.
# Used for docs/PERFORMANCE.md ("The web view").
#
#   scripts/web-cpu.sh [path/to/mecha10] [seconds]
set -euo pipefail
bin="${1:-target/release/mecha10}"
window="${2:-30}"
bin="$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")"
chrome="$(command -v chromium || command -v chromium-browser || command -v google-chrome)"
work="$(mktemp -d)"
cleanup() {
  [ -n "${browser:-}" ] && kill "$browser" 2>/dev/null || true
  [ -n "${dev:-}" ] && kill -INT "$dev" 2>/dev/null || true
  sleep 1
  rm -rf "$work"
}
trap cleanup EXIT
"$bin" init "$work/sim" >/dev/null
cd "$work/sim"
tick="$(getconf CLK_TCK)"
cpu() { awk '{print $14 + $15}' "/proc/$1/stat"; }
measure() { # $1: label; the dev process is $dev
  local a b
  a="$(cpu "$dev")"
  sleep "$window"
  b="$(cpu "$dev")"
  python3 -c "print('$1: %.2f %% of one core over ${window} s' % (($b - $a) / $tick / $window * 100))"
}
for round in 1 2 3; do
  "$bin" dev --mode simulation --headless --web-port 0 --for $((2 * window + 30)) \
    >"$work/dev.out" 2>"$work/dev.err" &
  dev=$!
  url=""
  for _ in $(seq 200); do
    url="$(grep -o 'web view at http://[^ ]*' "$work/dev.err" | head -1 | cut -d' ' -f4 || true)"
    [ -n "$url" ] && break
    sleep 0.1
  done
  [ -n "$url" ] || { cat "$work/dev.err"; exit 1; }
  sleep 5 # past start-up
  measure "round $round, no page"
  "$chrome" --headless=new --no-sandbox --disable-gpu --user-data-dir="$work/chrome-$round" \
    --window-size=1280,900 "$url" >/dev/null 2>&1 &
  browser=$!
  sleep 5 # the page opens, the view joins the bus
  measure "round $round, one page"
  kill "$browser" 2>/dev/null || true
  browser=""
  kill -INT "$dev"
  wait "$dev" || true
  dev=""
done
