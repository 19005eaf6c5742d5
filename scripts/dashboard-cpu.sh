#!/usr/bin/env bash
# What the `mecha10 dev` dashboard costs: the CPU time of the `mecha10 dev` process (the
# supervisor, the bus router and, with the dashboard, the dashboard) over a window, with the
# dashboard on a tmux terminal and with --headless, for an idle mode of ten nodes that print
# nothing once started: three framework nodes and seven custom ones that wait on a topic
# nobody publishes. Used for docs/PERFORMANCE.md ("The dev dashboard").
#
#   scripts/dashboard-cpu.sh [path/to/mecha10] [seconds]
#
# The custom nodes are built first (`mecha10 build --debug`, in the shared build cache; run
# `mecha10 build --prepare --debug` once beforehand to keep the framework's compile out of it).
set -euo pipefail
bin="${1:-target/release/mecha10}"
window="${2:-30}"
bin="$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")"
work="$(mktemp -d)"
trap 'tmux -L m10cpu kill-server 2>/dev/null || true; rm -rf "$work"' EXIT
"$bin" init "$work/idle" >/dev/null
cd "$work/idle"
"$bin" add llm-command --mode teleop >/dev/null
for i in 1 2 3 4 5 6 7; do
  mkdir -p "nodes/idle-$i/src" "configs/nodes/@local/idle-$i"
  cat >"nodes/idle-$i/Cargo.toml" <<TOML
[package]
name = "idle-$i"
version = "0.1.0"
edition = "2021"

[dependencies]
mecha10-core = "0.1"
serde = { version = "1.0", features = ["derive"] }
serde_json = "1.0"
TOML
  cat >"nodes/idle-$i/src/lib.rs" <<RUST
use mecha10_core::prelude::*;

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct IdleConfig {
    pub topics: TopicsConfig,
}

/// Waits on a topic nobody publishes, printing nothing.
#[derive(Debug, Node)]
#[node(name = "idle-$i")]
pub struct Idle;

#[async_trait]
impl NodeImpl for Idle {
    type Config = IdleConfig;

    async fn init(_config: Self::Config) -> Result<Self> {
        Ok(Idle)
    }

    async fn run(self, ctx: Context) -> Result<()> {
        while ctx.recv::<serde_json::Value>("input").await?.is_some() {}
        Ok(())
    }
}
RUST
  topics='{"topics": {"subscribes": [{"input": "/idle/nothing"}]}}'
  echo "{\"dev\": $topics, \"production\": $topics}" >"configs/nodes/@local/idle-$i/config.json"
done
python3 - <<'PY'
import json
p = 'mecha10.json'
s = json.load(open(p))
idle = ['idle-%d' % i for i in range(1, 8)]
s['nodes']['custom'] += [{'name': n, 'path': 'nodes/' + n, 'enabled': True} for n in idle]
s['lifecycle']['modes']['idle'] = {
    'nodes': ['@mecha10/listener', '@mecha10/teleop', '@mecha10/llm-command'] + idle}
json.dump(s, open(p, 'w'), indent=2)
PY
"$bin" build --debug >"$work/build.log" 2>&1 || { cat "$work/build.log"; exit 1; }
tick="$(getconf CLK_TCK)"
measure() {
  tmux -L m10cpu kill-server 2>/dev/null || true
  tmux -L m10cpu new-session -d -s d -x 120 -y 32 "'$bin' dev --mode idle --for $((window + 20)) $1"
  for _ in $(seq 100); do [ -f .mecha10/session.json ] && break; sleep 0.1; done
  sleep 5 # past start-up
  pid="$(python3 -c "import json; print(json.load(open('.mecha10/session.json'))['pid'])")"
  running="$(python3 -c "import json; print(sum(n['state'] == 'running' for n in json.load(open('.mecha10/session.json'))['nodes'].values()))")"
  a="$(awk '{print $14 + $15}' "/proc/$pid/stat")"
  sleep "$window"
  b="$(awk '{print $14 + $15}' "/proc/$pid/stat")"
  python3 -c "print('${1:-dashboard}: %.2f %% of one core over ${window} s, $running nodes running' % (($b - $a) / $tick / $window * 100))"
  tmux -L m10cpu kill-server 2>/dev/null || true
  sleep 1
}
measure ""
measure "--headless"
