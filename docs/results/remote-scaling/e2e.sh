#!/usr/bin/env bash
# End to end at replay ratio 0: 2 local actor processes vs the same 2 actors joining over
# loopback Zenoh (TCP, QUIC), MountainCar final preset, 20,000 episodes, 64 envs each.
set -euo pipefail
L=$1; out=$2; mkdir -p "$out"
export IOX2_LOG_LEVEL=Error
common="--env mountaincar-v1 --preset mountaincar-final --episodes 20000 --validation-episodes 0 --replay-ratio 0 --envs-per-actor 64 --quiet --seed 1"
echo "round,path,env_steps_per_s,updates_per_s,wall_s"
for round in 1 2 3; do
  for path in local tcp quic; do
    run="$out/r$round-$path"; rm -rf "$run"
    if [ "$path" = local ]; then
      "$L" --actors 2 $common --run-dir "$run" > /dev/null 2> "$run.log"
    else
      port=$((18800 + round * 10 + ${#path}))
      "$L" --actors 0 --remote-actors 2 --listen "$path/127.0.0.1:$port" $common --run-dir "$run" > /dev/null 2> "$run.log" &
      learner=$!
      while [ ! -f "$run/join.toml" ]; do sleep 0.05; done
      "$L" join "$run/join.toml" --actors 2 2> "$run.joiner.log" &
      joiner=$!
      wait "$learner"; wait "$joiner" || true
    fi
    python3 -c "
import json
s = json.load(open('$run/summary.json'))
print('$round,$path,%d,%d,%.2f' % (s['env_steps'] / s['wall_seconds'], s['updates'] / s['wall_seconds'], s['wall_seconds']))"
  done
done
