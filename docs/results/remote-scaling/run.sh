#!/usr/bin/env bash
# The learner's intake and updates/s as joining hosts are added: N joiner processes, each
# one actor of 64 MountainCar envs, connected straight to the listening learner over
# loopback Zenoh, replay ratio 0, 200,000 episodes (up to 40 M env steps), validation off.
set -euo pipefail
# Usage: run.sh LAUNCHER OUT_DIR; prints CSV: the medians of charts/SPS and
# charts/updates_per_second over each run (scalars.csv), its wall time and messages forwarded.
L=$1; out=$2
export IOX2_LOG_LEVEL=Error
common="--env mountaincar-v1 --preset mountaincar-final --episodes 200000 --validation-episodes 0 --replay-ratio 0 --envs-per-actor 64 --quiet --seed 1"
echo "round,joiners,median_env_steps_per_s,median_updates_per_s,wall_s,forwarded"
for round in 1 2; do
  for n in 1 2 4 8 16 32; do
    run="$out/r$round-n$n"; rm -rf "$run"
    port=$((17700 + n + 100 * round))
    "$L" --actors 0 --remote-actors "$n" --listen "tcp/127.0.0.1:$port" $common --run-dir "$run" 2> "$run.learner.log" &
    learner=$!
    while [ ! -f "$run/join.toml" ]; do sleep 0.05; done
    pids=()
    for k in $(seq "$n"); do "$L" join "$run/join.toml" --actors 1 2> "$run.joiner-$k.log" & pids+=($!); done
    wait "$learner"
    for p in "${pids[@]}"; do wait "$p" || true; done
    python3 -c "
import csv, json, statistics
s = json.load(open('$run/summary.json'))
rows = list(csv.DictReader(open('$run/scalars.csv')))
med = lambda tag: statistics.median(float(r['value']) for r in rows if r['tag'] == tag)
print('$round,$n,%d,%d,%.2f,%d' % (med('charts/SPS'), med('charts/updates_per_second'), s['wall_seconds'], s['network']['forwarded']))"
  done
done
