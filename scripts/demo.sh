#!/usr/bin/env bash
# The demo on the embedded simulator: `sim serve` on the default track and
# the bot driving it over SCR UDP, 2 laps, then both summaries.
#   scripts/demo.sh [TRACK] [LAPS]       (DEMO_PORT picks the UDP port, 3001)
# Training a policy first arrives with the trainer (issue 4); until then the
# bot drives with the runtime's built-in controller.
set -euo pipefail
cd "$(dirname "$0")/.."
TRACK="${1:-opgd-speedway}"
LAPS="${2:-2}"
PORT="${DEMO_PORT:-3001}"
cargo build --release -q -p sim -p bot
log="$(mktemp -d)"
target/release/sim serve --track "$TRACK" --laps "$LAPS" --port "$PORT" >"$log/race.txt" 2>"$log/sim.err" &
sim_pid=$!
trap 'kill $sim_pid 2>/dev/null || true' EXIT
echo "== bot (built-in controller) vs sim serve --track $TRACK --laps $LAPS on port $PORT"
target/release/bot --server "127.0.0.1:$PORT" --connect-timeout-s 20
wait "$sim_pid"
trap - EXIT
echo
echo "== the simulator's race result"
cat "$log/race.txt"
