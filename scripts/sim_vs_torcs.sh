#!/usr/bin/env bash
# The same driver in real TORCS (through the project's SCR robot) and in the
# embedded simulator (`sim serve`), on the same tracks: the sim-to-TORCS gap.
#   scripts/sim_vs_torcs.sh [MODEL] [TRACKS]     (default tracks: g-track-1,e-track-4,forza)
# Without MODEL the bot's built-in driver drives; `{track}` in MODEL is
# replaced by each track's name (one model per track). Each TORCS race also runs
# berniw and inferno (car1-trb1) for their best laps; laps: 3.
set -euo pipefail
cd "$(dirname "$0")/.."
MODEL="${1:-}"
TRACKS="${2:-g-track-1,e-track-4,forza}"
cargo build -q -p sim -p bot
torcs/build.sh >/dev/null
echo "driver: ${MODEL:-built-in}"
printf '%-12s %-10s %5s %10s %10s %8s\n' track where laps "best lap" "total" damage
for track in ${TRACKS//,/ }; do
  model_args=()
  [ -n "$MODEL" ] && model_args=(--model "${MODEL//\{track\}/$track}")
  torcs/race --track "$track" --laps 3 --opponents berniw,inferno --port 3401 --json "${model_args[@]}" > /tmp/opgd-torcs-race.json
  python3 - "$track" /tmp/opgd-torcs-race.json <<'PY'
import json, sys
track, path = sys.argv[1], sys.argv[2]
r = json.load(open(path))
for row in r["results"]:
    who = "TORCS" if row["module"] == "scr" else f"({row['module']})"
    print(f"{track:<12} {who:<10} {row['laps']:>5} {row['best_lap_s']:>10.3f} {row['time_s']:>10.3f} {row['damage']:>8.0f}")
PY
  target/debug/sim serve --track "$track" --laps 3 --port 3402 --json > /tmp/opgd-sim-race.json 2>/dev/null &
  sim_pid=$!
  target/debug/bot --server 127.0.0.1:3402 --json --connect-timeout-s 20 "${model_args[@]}" > /tmp/opgd-sim-bot.json
  wait "$sim_pid"
  python3 - "$track" /tmp/opgd-sim-bot.json <<'PY'
import json, sys
track, path = sys.argv[1], sys.argv[2]
b = json.load(open(path))
laps = b["lap_times"]
best = min(laps) if laps else float("nan")
print(f"{track:<12} {'simulator':<10} {len(laps):>5} {best:>10.3f} {sum(laps):>10.3f} {b['damage']:>8.0f}")
PY
done
