#!/usr/bin/env bash
# Runs one fuzz target for a number of seconds, on the stable toolchain.
#
#   scripts/fuzz.sh <parse|load> [seconds] [libFuzzer flags...]
#
#   parse  crates/mecha10-jsonc: JSON with comments, typed deserialization, error rendering
#   load   crates/mecha10-behavior-runtime: the behavior loader
#
# cargo-fuzz drives libFuzzer, which needs nightly-only rustc flags (-Z...). RUSTC_BOOTSTRAP=1
# lets the stable compiler accept them; nothing else about the toolchain changes. The
# sanitizer is off: neither crate nor mecha10-core has `unsafe`, so AddressSanitizer would
# halve the speed to guard code that cannot corrupt memory. Debug assertions and overflow
# checks stay on (cargo-fuzz's default), so arithmetic overflow is a crash.
#
# Seeds are read from fuzz/corpus/<target>/ (committed, small); what the fuzzer learns goes
# to fuzz/target/corpus/<target>/ and crashes to fuzz/artifacts/<target>/ (both ignored).
# A crash is replayed with: scripts/fuzz.sh <target> 0 fuzz/artifacts/<target>/crash-...
set -euo pipefail

CARGO_FUZZ_VERSION=0.13.2

target=${1:?usage: scripts/fuzz.sh <parse|load> [seconds] [libFuzzer flags...]}
seconds=${2:-600}
shift $(($# < 2 ? $# : 2))

case "$target" in
    parse) crate=crates/mecha10-jsonc ;;
    load) crate=crates/mecha10-behavior-runtime ;;
    *)
        echo "mecha10: fuzz: no target \`$target\`: the targets are parse and load" >&2
        exit 2
        ;;
esac

root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root/$crate"

if ! cargo fuzz --version >/dev/null 2>&1; then
    cargo install cargo-fuzz --locked --version "$CARGO_FUZZ_VERSION"
fi
# The fuzz workspace is outside the main one; start from the main lock file so it builds
# the same dependency versions that the tests do.
if [ ! -f fuzz/Cargo.lock ]; then
    cp "$root/Cargo.lock" fuzz/Cargo.lock
fi

export RUSTC_BOOTSTRAP=1
# The machines have 2 cores shared with other builds.
export CARGO_BUILD_JOBS=${CARGO_BUILD_JOBS:-1}
work=fuzz/target/corpus/$target
mkdir -p "$work" "fuzz/artifacts/$target"

if [ "$seconds" = 0 ]; then
    # Replay the given inputs once each.
    exec cargo fuzz run --sanitizer none "$target" "$@"
fi

# One process (no -jobs/-workers): the first corpus directory receives new inputs, the
# second (the seeds) is only read.
exec cargo fuzz run --sanitizer none "$target" "$work" "fuzz/corpus/$target" -- \
    -dict="fuzz/$target.dict" \
    -max_total_time="$seconds" \
    -max_len=8192 \
    -timeout=10 \
    -rss_limit_mb=2048 \
    -print_final_stats=1 \
    "$@"
