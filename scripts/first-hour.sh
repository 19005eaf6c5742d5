#!/usr/bin/env bash
# The first hour's framework compiles, as a new user meets them, from a fresh clone of this
# checkout with a fresh shared build directory: the README's install, the first `mecha10 dev`
# with a custom node (the framework, debug, into the shared build directory), `mecha10 build`
# (release, the same directory) and the spec's `cargo build --release --features
# target-robot` (the robot binary, which finds the release framework there). For each step,
# its wall time and how many crates cargo compiled. Used for docs/PERFORMANCE.md ("The first
# hour").
#
#   scripts/first-hour.sh [WORKDIR]     (default /tmp/first-hour; it is emptied first)
#
# CARGO_HOME is a fresh directory whose registry is the real one (downloaded sources are
# kept, nothing is compiled there yet), so the default shared build directory
# `{cargo-cache-home}/mecha10/build` starts empty as on a new machine.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
work="${1:-/tmp/first-hour}"
rm -rf "$work" && mkdir -p "$work/cargo-home"
git clone -q "$repo" "$work/mecha10"
ln -s "${CARGO_HOME:-$HOME/.cargo}/registry" "$work/cargo-home/registry"
export CARGO_HOME="$work/cargo-home"
unset CARGO_TARGET_DIR CARGO_BUILD_BUILD_DIR
step() { # label, command...: its wall time and compiled crates; its output in $work/<label>.log
  local label=$1 start end
  shift
  start=$(date +%s.%N)
  "$@" >"$work/$label.log" 2>&1
  end=$(date +%s.%N)
  python3 -c "print('$label: %.0f s, %d crates compiled' % ($end - $start, \
    sum(l.lstrip().startswith('Compiling ') for l in open('$work/$label.log'))))"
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
test -x target/release/my-robot
echo "end $(date -u +%H:%M:%S), load $(cut -d' ' -f1 /proc/loadavg)"
echo "robot binary: $(ls -l target/release/my-robot | awk '{print $5}') bytes; compiled by the last step:"
grep -E '^\s*Compiling ' "$work/robot-binary.log" | sed 's/^ */  /'
