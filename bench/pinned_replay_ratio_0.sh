#!/bin/bash
# The learner's updates/s at replay ratio 0 with 1, 2 and 4 actors (MCV1 final preset, 64
# envs per actor, 300,000 episodes), with the learner given a core of its own (taskset:
# the learner on core 0, every actor on core 1, set as each process starts) and unpinned,
# in interleaved rounds. On a 2-core machine this is "a core per process" for the learner:
# the actors share the other core, each throttled to its share of it.
#
#     bash bench/pinned_replay_ratio_0.sh [ROUNDS] [OUT_DIR]   # a line per run:
#     actors pinned|free round updates wall_seconds updates/s env_steps/s
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-5}
out=${2:-$(mktemp -d)}
mkdir -p "$out"
launcher=./target/release/launcher
[ -x $launcher ] || { echo "build first: cargo build --release --workspace" >&2; exit 2; }
one() {
  local actors=$1 pin=$2 round=$3
  local dir=$out/a$actors-$pin-r$round
  rm -rf "$dir"
  $launcher --env mountaincar-v1 --preset mountaincar-final --actors "$actors" \
    --replay-ratio 0 --envs-per-actor 64 --episodes 300000 --validation-episodes 0 \
    --run-dir "$dir" > "$dir.out" 2> "$dir.err" &
  local launcher_pid=$!
  if [ "$pin" = pinned ]; then
    local started=no
    for _ in $(seq 1 500); do
      if grep -q "learner started (pid" "$dir.err" \
        && [ "$(grep -c "actor [0-9]* started (pid" "$dir.err")" -ge "$actors" ]; then
        started=yes
        break
      fi
      sleep 0.01
    done
    [ $started = yes ] || { echo "the run in $dir did not start its processes within 5 s" >&2; exit 1; }
    taskset -a -p -c 0 "$(grep -o "learner started (pid [0-9]*" "$dir.err" | grep -o "[0-9]*$")" > /dev/null
    for pid in $(grep -o "actor [0-9]* started (pid [0-9]*" "$dir.err" | grep -o "[0-9]*$"); do
      taskset -a -p -c 1 "$pid" > /dev/null
    done
  fi
  wait $launcher_pid
  python3 -c "
import json; s = json.load(open('$dir/summary.json'))
print('$actors $pin $round', s['updates'], round(s['wall_seconds'], 2),
      round(s['updates'] / s['wall_seconds']), round(s['env_steps'] / s['wall_seconds']))"
}
for round in $(seq 1 "$rounds"); do
  for actors in 1 2 4; do
    for pin in pinned free; do one $actors $pin "$round"; done
  done
done
