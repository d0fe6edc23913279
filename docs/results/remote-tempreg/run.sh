#!/usr/bin/env bash
# The final V4.1 agent trained with remote actors only: a listening learner
# (`--actors 0 --remote-actors 2`) and one joiner with two actors over Zenoh on loopback,
# replay ratio 1, seeds 1-5, one run at a time; to set beside final-tempreg's single
# process and distributed-tempreg's two local actor processes (same preset and seeds).
# Usage: run.sh LAUNCHER OUT_DIR. A seed whose summary.json exists is skipped (resumable).
set -euo pipefail
launcher=$1
out=$2
export IOX2_LOG_LEVEL=Error
for seed in 1 2 3 4 5; do
  run="$out/seed-$seed"
  [ -f "$run/summary.json" ] && continue
  rm -rf "$run"
  port=$((17600 + seed))
  "$launcher" --env tempreg-v4.1 --preset tempreg-final --seed "$seed" --actors 0 --remote-actors 2 \
    --listen "tcp/127.0.0.1:$port" --quiet --run-dir "$run" 2> "$out/seed-$seed.learner.log" &
  learner=$!
  while [ ! -f "$run/join.toml" ]; do sleep 0.1; done
  "$launcher" join "$run/join.toml" --actors 2 2> "$out/seed-$seed.joiner.log"
  wait "$learner"
done
