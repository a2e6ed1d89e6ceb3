#!/usr/bin/env bash
# Runs every fuzz target for N seconds (default 60) on the stable toolchain.
# The corpus is seeded from the real TORCS captures in tests/data/torcs/
# and the track and car files of torcs-data.
#   scripts/fuzz.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER_TARGET="${1:-60}"
# cargo-fuzz needs nightly-only sanitizer flags; RUSTC_BOOTSTRAP lets the
# stable compiler accept them, so no nightly toolchain is needed.
export RUSTC_BOOTSTRAP=1
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked

corpus=fuzz/corpus
traces=tests/data/torcs
seed_lines() { # KIND TARGET: every 200th line of that kind, one file each
  local kind="$1" target="$2" i=0
  mkdir -p "$corpus/$target"
  for t in "$traces"/*.scr-trace.gz; do
    zcat "$t" | grep "^$kind " | sed -n '1~200p' | while IFS= read -r line; do
      i=$((i + 1)); printf '%s' "${line:2}" > "$corpus/$target/$(basename "$t" .scr-trace.gz)-$kind-$i"
    done
  done
}
seed_lines S sensors_roundtrip
seed_lines R sensors_roundtrip
seed_lines A action_parse
mkdir -p "$corpus/init_parse"
printf 'SCR(init -90 -75 -60 -45 -30 -20 -15 -10 -5 0 5 10 15 20 30 45 60 75 90)' > "$corpus/init_parse/standard"
printf 'SCR(init -45 0 45)' > "$corpus/init_parse/short-fan"
cargo run -q -p export --features std --example seed_model -- "$corpus/model_load"
# Track and car XML from torcs-data (installed by make setup) and the bundled tracks.
data="${TORCS_DATA:-/usr/share/games/torcs}"
mkdir -p "$corpus/track_load" "$corpus/car_load"
cp sim/tracks/*.xml "$corpus/track_load/"
for f in "$data"/tracks/*/*/*.xml; do [ -f "$f" ] && cp "$f" "$corpus/track_load/"; done
for f in "$data"/cars/*/*.xml "$data"/categories/*.xml; do [ -f "$f" ] && cp "$f" "$corpus/car_load/"; done

cd fuzz
cargo fuzz build -O
for target in sensors_roundtrip action_parse init_parse model_load track_load car_load; do
  echo "== fuzz $target for ${SECONDS_PER_TARGET}s"
  log="$(mktemp)"
  status=0
  cargo fuzz run -O "$target" "corpus/$target" -- \
    -max_total_time="$SECONDS_PER_TARGET" -print_final_stats=1 >"$log" 2>&1 || status=$?
  grep -E '^Done|stat::number_of_executed_units' "$log" || true
  if [ "$status" -ne 0 ]; then
    tail -n 60 "$log" >&2
    echo "fuzz target $target failed (exit $status): reproducer in fuzz/artifacts/$target/" >&2
    exit 1
  fi
  rm -f "$log"
done
