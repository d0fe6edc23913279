#!/bin/bash
# Can the agents' network hold the planner's policy? (docs/results/README.md, "Can the
# network hold the planner's policy"). Teaches each configuration's network the planner
# (`launcher imitate`: behaviour cloning, or DAgger rounds; its actions, or with `--fit
# values` its action values, with `--fit advantages` those less their mean; under a config
# with advantage learning's α, its fixed point of them; with `--fit one-value` one drawn
# action's value per demonstration; with `--window N`, only the latest N demonstrations
# held, as Q-learning's replay memory; with `--first-acted-by random`, the first round's
# episodes random, as Q-learning's first ones explore; with `--gamma 0.9` or 0.95, the planner
# planning at that discount, its values those of the shorter horizon; with `--preset
# tempreg-final-first-target`, every episode started at its first target), then tests
# the network on every scenario of its env, 1000 episodes each, as the experiments test
# their agents:
#
#     bash bench/imitation_tempreg.sh [RUNS_DIR] [OUT_DIR] [NAME...]
#
# RUNS_DIR (default runs/imitate) holds the networks; a run whose imitation.csv has all its
# rows is kept, one that stopped short is begun again. OUT_DIR (default
# docs/results/imitation-tempreg) gets NAME/config.toml, NAME/imitation.csv and
# NAME/SCENARIO.json (`eval --json`), and summary.csv of them all beside the planner
# (`bench/imitation_summary.py`). Without NAMEs every configuration runs. LAUNCHER names
# the binary (default target/release/launcher; a copy lets a build go on meanwhile).
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-runs/imitate}
out=${2:-docs/results/imitation-tempreg}
shift $(( $# < 2 ? $# : 2 ))
launcher=${LAUNCHER:-./target/release/launcher}
[ -x "$launcher" ] || { echo "build first: cargo build --release --workspace" >&2; exit 2; }
configs=$(mktemp -d)
trap 'rm -rf "$configs"' EXIT
printf 'learner.hidden = [256, 256]\n' > "$configs/wide.toml"
printf 'observation_scaling = "raw-countdown"\n' > "$configs/raw-countdown.toml"
printf 'learner.learning_rate = 2.5e-3\n' > "$configs/lr-2.5e-3.toml"
printf 'learner.advantage_learning = 0.9\n' > "$configs/al-0.9.toml"
printf 'learner.network = "dueling"\n' > "$configs/dueling.toml"
# NAME ROUNDS EPOCHS FLAGS... (500 episodes a round unless FLAGS say). The -window runs
# take Q-learning's data and steps at the final preset: 1500 episodes (V4.0's 1000), the
# latest 57,600 transitions held, a step of 256 per transition (64 passes over the window
# per 50 episodes of 288 steps).
configurations=(
  "v41-bc 1 20 --env tempreg-v4.1"
  "v41-dagger 6 10 --env tempreg-v4.1"
  "v41-dagger-seed1 6 10 --env tempreg-v4.1 --seed 1"
  "v41-raw-dagger 6 10 --env tempreg-v4.1 --preset tempreg-final-raw"
  "v41-raw-dagger-seed1 6 10 --env tempreg-v4.1 --preset tempreg-final-raw --seed 1"
  "v41-wide-dagger 4 10 --env tempreg-v4.1 --config $configs/wide.toml"
  "v41-raw-countdown-dagger 6 10 --env tempreg-v4.1 --config $configs/raw-countdown.toml"
  "v41-lr-dagger 6 10 --env tempreg-v4.1 --config $configs/lr-2.5e-3.toml"
  "v41-values-dagger 6 10 --env tempreg-v4.1 --fit values"
  "v41-values-dagger-seed1 6 10 --env tempreg-v4.1 --fit values --seed 1"
  "v41-wide-values-dagger 6 10 --env tempreg-v4.1 --config $configs/wide.toml --fit values"
  "v41-raw-values-dagger 6 10 --env tempreg-v4.1 --preset tempreg-final-raw --fit values"
  "v41-values-dagger-12 12 5 --env tempreg-v4.1 --fit values"
  "v41-advantages-dagger 6 10 --env tempreg-v4.1 --fit advantages"
  "v41-advantages-dagger-seed1 6 10 --env tempreg-v4.1 --fit advantages --seed 1"
  "v40-advantages-dagger 6 10 --env tempreg-v4.0 --fit advantages"
  "v41-lr-values-dagger 6 10 --env tempreg-v4.1 --config $configs/lr-2.5e-3.toml --fit values"
  "v41-al0.9-values-dagger 6 10 --env tempreg-v4.1 --config $configs/al-0.9.toml --fit values"
  "v41-dueling-values-dagger 6 10 --env tempreg-v4.1 --config $configs/dueling.toml --fit values"
  "v41-dueling-values-dagger-seed1 6 10 --env tempreg-v4.1 --config $configs/dueling.toml --fit values --seed 1"
  "v41-dueling-one-value-dagger 6 10 --env tempreg-v4.1 --config $configs/dueling.toml --fit one-value"
  "v41-dueling-one-value-dagger-80 6 80 --env tempreg-v4.1 --config $configs/dueling.toml --fit one-value"
  "v41-dueling-one-value-window 30 64 --env tempreg-v4.1 --config $configs/dueling.toml --fit one-value --episodes 50 --window 57600"
  "v41-dueling-one-value-window-seed1 30 64 --env tempreg-v4.1 --config $configs/dueling.toml --fit one-value --episodes 50 --window 57600 --seed 1"
  "v41-one-value-window 30 64 --env tempreg-v4.1 --fit one-value --episodes 50 --window 57600"
  "v41-dueling-one-value-window-random 30 64 --env tempreg-v4.1 --config $configs/dueling.toml --fit one-value --episodes 50 --window 57600 --first-acted-by random"
  "v41-dueling-one-value-window-random-seed1 30 64 --env tempreg-v4.1 --config $configs/dueling.toml --fit one-value --episodes 50 --window 57600 --first-acted-by random --seed 1"
  "v41-one-value-window-seed1 30 64 --env tempreg-v4.1 --fit one-value --episodes 50 --window 57600 --seed 1"
  "v40-dagger 6 10 --env tempreg-v4.0"
  "v40-raw-dagger 6 10 --env tempreg-v4.0 --preset tempreg-final-raw"
  "v40-values-dagger 6 10 --env tempreg-v4.0 --fit values"
  "v41-values-dagger-gamma-0.9 6 10 --env tempreg-v4.1 --fit values --gamma 0.9"
  "v41-values-dagger-gamma-0.9-seed1 6 10 --env tempreg-v4.1 --fit values --gamma 0.9 --seed 1"
  "v41-one-value-window-gamma-0.9 30 64 --env tempreg-v4.1 --fit one-value --episodes 50 --window 57600 --gamma 0.9"
  "v41-one-value-window-gamma-0.9-seed1 30 64 --env tempreg-v4.1 --fit one-value --episodes 50 --window 57600 --gamma 0.9 --seed 1"
  "v41-one-value-window-gamma-0.95 30 64 --env tempreg-v4.1 --fit one-value --episodes 50 --window 57600 --gamma 0.95"
  "v41-one-value-window-gamma-0.95-seed1 30 64 --env tempreg-v4.1 --fit one-value --episodes 50 --window 57600 --gamma 0.95 --seed 1"
  "v41-dagger-gamma-0.9 6 10 --env tempreg-v4.1 --gamma 0.9"
  "v41-raw-one-value-window 30 64 --env tempreg-v4.1 --preset tempreg-final-raw --fit one-value --episodes 50 --window 57600"
  "v41-raw-one-value-window-seed1 30 64 --env tempreg-v4.1 --preset tempreg-final-raw --fit one-value --episodes 50 --window 57600 --seed 1"
  "v40-one-value-window 20 64 --env tempreg-v4.0 --fit one-value --episodes 50 --window 57600"
  "v40-one-value-window-seed1 20 64 --env tempreg-v4.0 --fit one-value --episodes 50 --window 57600 --seed 1"
  "v41-advantages-dagger-gamma-0.9 6 10 --env tempreg-v4.1 --fit advantages --gamma 0.9"
  "v41-first-target-one-value-window 30 64 --env tempreg-v4.1 --preset tempreg-final-first-target --fit one-value --episodes 50 --window 57600"
  "v41-first-target-one-value-window-seed1 30 64 --env tempreg-v4.1 --preset tempreg-final-first-target --fit one-value --episodes 50 --window 57600 --seed 1"
  "v40-first-target-one-value-window 20 64 --env tempreg-v4.0 --preset tempreg-final-first-target --fit one-value --episodes 50 --window 57600"
  "v40-first-target-one-value-window-seed1 20 64 --env tempreg-v4.0 --preset tempreg-final-first-target --fit one-value --episodes 50 --window 57600 --seed 1"
)
scenarios="standard switch-12 switch-144 hot small-changes fast-small"
for configuration in "${configurations[@]}"; do
  read -r name rounds epochs flags <<< "$configuration"
  if [ $# -gt 0 ] && [[ ! " $* " =~ " $name " ]]; then continue; fi
  dir=$runs/$name
  if [ "$(tail -n +2 "$dir/imitation.csv" 2>/dev/null | wc -l)" -ne $((rounds * epochs)) ]; then
    rm -rf "$dir"
    episodes=(--episodes 500)
    if [[ " $flags " == *" --episodes "* ]]; then episodes=(); fi
    # shellcheck disable=SC2086 # the flags are words
    "$launcher" imitate $flags "${episodes[@]}" --rounds "$rounds" --epochs "$epochs" --run-dir "$dir"
  fi
  mkdir -p "$out/$name"
  cp "$dir/config.toml" "$dir/imitation.csv" "$out/$name/"
  for scenario in $scenarios; do
    "$launcher" eval --model "$dir" --scenario "$scenario" --episodes 1000 --json > "$out/$name/$scenario.json"
  done
done
python3 bench/imitation_summary.py "$out"
