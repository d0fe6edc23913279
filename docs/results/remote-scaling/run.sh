#!/usr/bin/env bash
# The learner's intake and updates/s as joining hosts are added: N joiner processes, each
# one actor of 64 MountainCar envs, over loopback Zenoh, replay ratio 0, 200,000 episodes
# (up to 40 M env steps), validation off. Each PATH is `direct` (every joiner a client of
# the listening learner) or `relay` (every joiner a client of one `launcher relay`, the
# only session the learner sees); in each round the paths alternate at every N.
set -euo pipefail
# Usage: run.sh LAUNCHER OUT_DIR [PATH...] (default: direct); prints CSV: the medians of
# charts/SPS and charts/updates_per_second over each run (scalars.csv), its wall time and
# messages forwarded.
L=$1; out=$2; shift 2
mkdir -p "$out"
paths=("${@:-direct}")
export IOX2_LOG_LEVEL=Error
common="--env mountaincar-v1 --preset mountaincar-final --episodes 200000 --validation-episodes 0 --replay-ratio 0 --envs-per-actor 64 --quiet --seed 1"
echo "round,path,joiners,median_env_steps_per_s,median_updates_per_s,wall_s,forwarded"
for round in 1 2; do
  for n in 1 2 4 8 16 32; do
    for path in "${paths[@]}"; do
      run="$out/r$round-$path-n$n"; rm -rf "$run" "$run.relay.toml"
      port=$((17700 + n + 100 * round))
      "$L" --actors 0 --remote-actors "$n" --listen "tcp/127.0.0.1:$port" $common --run-dir "$run" > /dev/null 2> "$run.learner.log" &
      learner=$!
      while [ ! -f "$run/join.toml" ]; do sleep 0.05; done
      ticket="$run/join.toml"; relay=
      if [ "$path" = relay ]; then
        "$L" relay "$ticket" --listen "tcp/127.0.0.1:$((port + 50))" --ticket-out "$run.relay.toml" 2> "$run.relay.log" &
        relay=$!
        while [ ! -f "$run.relay.toml" ]; do sleep 0.05; done
        ticket="$run.relay.toml"
      fi
      pids=()
      for k in $(seq "$n"); do "$L" join "$ticket" --actors 1 2> "$run.joiner-$k.log" & pids+=($!); done
      wait "$learner"
      for p in "${pids[@]}" $relay; do wait "$p" || true; done
      python3 -c "
import csv, json, statistics
s = json.load(open('$run/summary.json'))
rows = list(csv.DictReader(open('$run/scalars.csv')))
med = lambda tag: statistics.median(float(r['value']) for r in rows if r['tag'] == tag)
print('$round,$path,$n,%d,%d,%.2f,%d' % (med('charts/SPS'), med('charts/updates_per_second'), s['wall_seconds'], s['network']['forwarded']))"
    done
  done
done
