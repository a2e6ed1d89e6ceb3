#!/usr/bin/env bash
# The demo on the embedded simulator: train a small OPGD policy, export it,
# then drive 2 laps with it over SCR UDP (`sim serve` + `bot`).
#   scripts/demo.sh [TRACK]      (DEMO_PORT picks the UDP port, default 3001)
#
# The training budget fits a laptop CPU: a behaviour-cloning warm start from
# the runtime's built-in controller (10,000 steps), then OPGD fine-tuning to
# 14,000 steps with the actor's learning rate at 1e-6 and the actor held for
# the first 3,000 critic updates, with a 2-lap evaluation every 2,000 steps
# (measured on the simulator whose body pitches on its springs, RESULTS
# section 19: 1e-6 takes the warm start's 66.0 s flying lap to 62.2 s,
# clean, at 8,000 steps; 2e-6 and 3e-6, the earlier pick, cut the first
# corner from 8,000 steps and keep only the warm start; 1e-5 left the track
# from 6,000 steps once the simulator's wheel loads took TORCS's, and 1e-4
# undoes the warm start within a few thousand updates). The
# bot drives the evaluation-best model (best.model); policy.model is the
# final one.
set -euo pipefail
cd "$(dirname "$0")/.."
TRACK="${1:-opgd-speedway}"
PORT="${DEMO_PORT:-3001}"
RUN="runs/demo"
# The dev profile is optimised (see Cargo.toml) and shares `make test`'s build.
cargo build -q -p sim -p bot -p trainer
rm -rf "$RUN"
echo "== training OPGD on $TRACK (embedded simulator)"
start=$(date +%s)
# The warm-started recipe keeps DDPG-Keras-Torcs's episode rules, critic and
# noise (a decision every tick, no crash penalty, one critic, tau 0.001,
# Ornstein-Uhlenbeck noise): the trainer's defaults are the from-scratch recipe.
target/debug/trainer train --algo opgd --track "$TRACK" --out "$RUN" --steps 14000 --lr-actor 1e-6 \
  --imitate 10000 --actor-warmup 3000 --noise-start 0.2 --noise-decay 2e-5 --eval-every 2000 \
  --action-repeat 1 --gamma 0.99 --crash-penalty 0 --stall-ticks 0 --edge 1 --actor-lr-end 1 --critics 1 --tau 0.001 \
  --noise ornstein-uhlenbeck --brake-bias 0 --brake-chance 0 --random-starts 0 --refine-steps 0
echo "training took $(( $(date +%s) - start )) s"
echo
echo "== evaluation with the runtime (best.model, then policy.model)"
target/debug/trainer eval --model "$RUN/best.model" --tracks "$TRACK" --laps 2
target/debug/trainer eval --model "$RUN/policy.model" --tracks "$TRACK" --laps 2 | tail -n 1
echo
log="$(mktemp -d)"
target/debug/sim serve --track "$TRACK" --laps 2 --port "$PORT" >"$log/race.txt" 2>"$log/sim.err" &
sim_pid=$!
trap 'kill $sim_pid 2>/dev/null || true' EXIT
echo "== bot --model $RUN/best.model vs sim serve --track $TRACK --laps 2 on port $PORT"
target/debug/bot --server "127.0.0.1:$PORT" --track "$TRACK" --model "$RUN/best.model" --connect-timeout-s 20 --json > "$log/bot.json"
wait "$sim_pid"
trap - EXIT
# The acceptance: 2 laps, never off the track (|trackPos| <= 1 every tick).
python3 - "$log/bot.json" <<'PY'
import json, sys
b = json.load(open(sys.argv[1]))
c = b["compute"]
print(f"bot: {b['ticks']} ticks, laps {[round(t, 3) for t in b['lap_times']]}, max |trackPos| "
      f"{b['max_abs_track_pos']:.3f}, damage {b['damage']:.0f}, {b['server_timeouts']} server timeouts, "
      f"compute p50 {c['p50_us']:.0f} us, p99 {c['p99_us']:.0f} us, max {c['max_us']:.0f} us")
if b["laps"] < 2 or b["max_abs_track_pos"] > 1.0:
    sys.exit(f"demo: the policy did not drive 2 clean laps (laps {b['laps']}, max |trackPos| {b['max_abs_track_pos']:.3f})")
PY
echo
echo "== the simulator's race result"
cat "$log/race.txt"
echo
echo "plots: $RUN/train.png   metrics: $RUN/metrics.csv   models: $RUN/best.model, $RUN/policy.model"
