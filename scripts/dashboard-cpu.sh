#!/usr/bin/env bash
# What the `mecha10 dev` dashboard costs: the CPU time of the `mecha10 dev` process (the
# supervisor, the bus router and, with the dashboard, the dashboard) over a window, with the
# dashboard on a tmux terminal and with --headless, for an idle mode: nodes that print
# nothing once started. Used for docs/PERFORMANCE.md ("The dev dashboard").
#
#   scripts/dashboard-cpu.sh [path/to/mecha10] [seconds]
set -euo pipefail
bin="${1:-target/release/mecha10}"
window="${2:-30}"
bin="$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")"
work="$(mktemp -d)"
trap 'tmux -L m10cpu kill-server 2>/dev/null || true; rm -rf "$work"' EXIT
"$bin" init "$work/idle" >/dev/null
cd "$work/idle"
"$bin" add llm-command --mode teleop >/dev/null
python3 - <<'PY'
import json
p = 'mecha10.json'
s = json.load(open(p))
s['lifecycle']['modes']['idle'] = {'nodes': ['@mecha10/listener', '@mecha10/teleop', '@mecha10/llm-command']}
json.dump(s, open(p, 'w'), indent=2)
PY
tick="$(getconf CLK_TCK)"
measure() {
  tmux -L m10cpu kill-server 2>/dev/null || true
  tmux -L m10cpu new-session -d -s d -x 120 -y 32 "'$bin' dev --mode idle --for $((window + 20)) $1"
  for _ in $(seq 100); do [ -f .mecha10/session.json ] && break; sleep 0.1; done
  sleep 5 # past start-up
  pid="$(python3 -c "import json; print(json.load(open('.mecha10/session.json'))['pid'])")"
  a="$(awk '{print $14 + $15}' "/proc/$pid/stat")"
  sleep "$window"
  b="$(awk '{print $14 + $15}' "/proc/$pid/stat")"
  python3 -c "print('${1:-dashboard}: %.2f %% of one core over ${window} s' % (($b - $a) / $tick / $window * 100))"
  tmux -L m10cpu kill-server 2>/dev/null || true
  sleep 1
}
measure ""
measure "--headless"
