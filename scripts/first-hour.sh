#!/usr/bin/env bash
# The first hour's four framework compiles, as a new user meets them, from a fresh clone of
# this checkout with fresh caches: the README's install, the first `mecha10 dev` with a custom
# node (the framework, debug, into the shared build cache), `mecha10 build` (release, into the
# cache) and the spec's `cargo build --release --features target-robot` (the robot binary, in
# the project's own target directory). Used for docs/PERFORMANCE.md ("The first hour").
#
#   scripts/first-hour.sh [WORKDIR]     (default /tmp/first-hour; it is emptied first)
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
work="${1:-/tmp/first-hour}"
rm -rf "$work" && mkdir -p "$work"
git clone -q "$repo" "$work/mecha10"
export MECHA10_CACHE_DIR="$work/cache"
step() { # label, command...: its wall time; its output in $work/<label>.log
  local label=$1 start end
  shift
  start=$(date +%s.%N)
  "$@" >"$work/$label.log" 2>&1
  end=$(date +%s.%N)
  python3 -c "print('$label: %.0f s' % ($end - $start))"
}
echo "start $(date -u +%H:%M:%S), load $(cut -d' ' -f1 /proc/loadavg)"
cd "$work/mecha10"
CARGO_TARGET_DIR="$work/install-target" step install \
  cargo install --path crates/mecha10-cli --locked --root "$work/root"
mecha10="$work/root/bin/mecha10"
cd "$work" && "$mecha10" init my-robot >/dev/null && cd my-robot
"$mecha10" new node my-node >/dev/null
step dev-with-a-custom-node "$mecha10" dev --for 5 --headless --no-web
step build "$mecha10" build
step robot-binary cargo build --release --features target-robot
echo "end $(date -u +%H:%M:%S), load $(cut -d' ' -f1 /proc/loadavg)"
