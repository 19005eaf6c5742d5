#!/usr/bin/env bash
# Custom-node build times with the shared build cache (docs/PERFORMANCE.md, "Custom-node
# builds"):
#   1. the one-time `mecha10 build --prepare --debug`, into an empty cache;
#   2. a new project's first `mecha10 build --debug` with the README's custom node;
#   3. the rebuild after an edit to that node's source;
#   4. a second new project's first build, which reuses the same cache.
#
# Usage: [MECHA10_CACHE_DIR=DIR] scripts/custom-node-build-times.sh [--warm]
#   --warm  use your real cache (~/.cache/mecha10) instead of an empty one, skipping the cold
#           prepare's cost if it is already there.
#   MECHA10_CACHE_DIR  the cache to fill and keep (default: an empty one, removed at the end).
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

cargo build --quiet -p mecha10-cli --manifest-path "$root/Cargo.toml"
mecha10="${CARGO_TARGET_DIR:-$root/target}/debug/mecha10"
unset CARGO_TARGET_DIR
if [[ "${1:-}" != "--warm" && -z "${MECHA10_CACHE_DIR:-}" ]]; then
    export MECHA10_CACHE_DIR="$work/cache"
fi

# Runs the command with its output in $work/last.log and prints how long it took; on failure
# shows the output (on stderr, past the command substitution) and stops the script.
seconds() {
    local start end
    start=$(date +%s.%N)
    if ! "$@" >"$work/last.log" 2>&1; then
        echo "failed: $*" >&2
        cat "$work/last.log" >&2
        return 1
    fi
    end=$(date +%s.%N)
    awk "BEGIN { printf \"%.1f\", $end - $start }"
}

new_project() {
    local name=$1
    (cd "$work" && "$mecha10" init "$name" >/dev/null 2>&1)
    local project="$work/$name"
    local fixture="$root/crates/mecha10-cli/tests/fixtures/my-custom-node"
    mkdir -p "$project/nodes" "$project/configs/nodes/@local/my-custom-node"
    cp -r "$fixture/crate" "$project/nodes/my-custom-node"
    cp "$fixture/config.json" "$project/configs/nodes/@local/my-custom-node/config.json"
    python3 - "$project/mecha10.json" <<'EOF'
import json, sys
path = sys.argv[1]
project = json.load(open(path))
project["nodes"]["custom"].append(
    {"name": "my-custom-node", "path": "nodes/my-custom-node", "enabled": True})
project["lifecycle"]["modes"]["dev"]["nodes"].append("my-custom-node")
json.dump(project, open(path, "w"), indent=2)
EOF
    echo "$project"
}

echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
echo "rustc: $(rustc --version)"
echo "cache: ${MECHA10_CACHE_DIR:-~/.cache/mecha10}"

prepare=$(seconds "$mecha10" build --prepare --debug) || exit 1
echo "prepare (debug):             ${prepare} s"

first=$(new_project first-robot)
build1=$(seconds "$mecha10" build --debug --project "$first") || exit 1
echo "first custom-node build:     ${build1} s"
grep -o "Compiling [^ ]*" "$work/last.log" | sed 's/^/    /' || true

echo "// an edit" >>"$first/nodes/my-custom-node/src/lib.rs"
edit=$(seconds "$mecha10" build --debug --project "$first") || exit 1
echo "rebuild after an edit:       ${edit} s"
grep -o "Compiling [^ ]*" "$work/last.log" | sed 's/^/    /' || true

second=$(new_project second-robot)
build2=$(seconds "$mecha10" build --debug --project "$second") || exit 1
echo "second project's first build: ${build2} s"
grep -o "Compiling [^ ]*" "$work/last.log" | sed 's/^/    /' || true
