#!/usr/bin/env bash
# End to end at replay ratio 0, MountainCar final preset, 20,000 episodes, 2 actors x 64
# envs, each PATH in turn, three interleaved rounds:
#   local                  2 local actor processes (shared memory)
#   tcp (loopback-tcp), quic   the 2 actors on a joiner over loopback Zenoh
#   veth-tcp, veth-quic    the learner and the joiner in two network namespaces joined by
#                          a veth pair, each with its own /dev/shm and XDG_RUNTIME_DIR (as
#                          tests/src/hosts.rs makes them; needs root; removed on exit)
set -euo pipefail
# Usage: e2e.sh LAUNCHER OUT_DIR PATH...; prints CSV (env steps/s and updates/s from
# summary.json's env_steps, updates and wall_seconds).
L=$(readlink -f "$1"); out=$(readlink -f "$2"); shift 2; paths=("$@")
mkdir -p "$out"
export IOX2_LOG_LEVEL=Error
common="--env mountaincar-v1 --preset mountaincar-final --episodes 20000 --validation-episodes 0 --replay-ratio 0 --envs-per-actor 64 --quiet --seed 1"
id=$$; a=rlsb-$id-a; b=rlsb-$id-b; va=rvb${id}a; vb=rvb${id}b
if [[ " ${paths[*]} " == *" veth-"* ]]; then
  rt=$(mktemp -d); mkdir -m 700 "$rt/a" "$rt/b"
  cleanup() {
    for ns in $a $b; do for p in $(ip netns pids $ns 2>/dev/null); do kill -9 $p 2>/dev/null || true; done; done
    ip link del $va 2>/dev/null || true; ip netns del $a 2>/dev/null || true; ip netns del $b 2>/dev/null || true
    rm -rf "$rt"
  }
  trap cleanup EXIT
  ip netns add $a; ip netns add $b
  ip link add $va type veth peer name $vb
  ip link set $va netns $a; ip link set $vb netns $b
  ip -n $a addr add 10.251.7.1/24 dev $va; ip -n $b addr add 10.251.7.2/24 dev $vb
  for ns in $a $b; do ip -n $ns link set lo up; done
  ip -n $a link set $va up; ip -n $b link set $vb up
fi
# host NS RUNTIME_DIR COMMAND...: COMMAND in NS with its own /dev/shm.
host() {
  local ns=$1 dir=$2; shift 2
  XDG_RUNTIME_DIR=$dir ip netns exec "$ns" unshare --ipc --mount --propagation private -- \
    sh -c 'mount -t tmpfs rls-shm /dev/shm && exec "$0" "$@"' "$@"
}
echo "round,path,env_steps_per_s,updates_per_s,wall_s"
for round in 1 2 3; do
  for path in "${paths[@]}"; do
    run="$out/r$round-$path"; rm -rf "$run"
    port=$((19900 + round * 10 + ${#path}))
    if [ "$path" = local ]; then
      "$L" --actors 2 $common --run-dir "$run" > /dev/null 2> "$run.log"
    else
      case $path in
        tcp|loopback-tcp) learner_at=(env); joiner_at=(env); endpoint=tcp/127.0.0.1:$port; beyond= ;;
        quic) learner_at=(env); joiner_at=(env); endpoint=quic/127.0.0.1:$port; beyond= ;;
        veth-tcp|veth-quic) learner_at=(host $a "$rt/a"); joiner_at=(host $b "$rt/b")
          endpoint=${path#veth-}/10.251.7.1:$port; beyond=--listen-beyond-loopback ;;
        *) echo "unknown path $path" >&2; exit 2 ;;
      esac
      "${learner_at[@]}" "$L" --actors 0 --remote-actors 2 --listen "$endpoint" $beyond $common --run-dir "$run" > /dev/null 2> "$run.log" &
      learner=$!
      while [ ! -f "$run/join.toml" ]; do sleep 0.05; done
      "${joiner_at[@]}" "$L" join "$run/join.toml" --actors 2 2> "$run.joiner.log" &
      joiner=$!
      wait "$learner"; wait "$joiner" || true
    fi
    python3 -c "
import json
s = json.load(open('$run/summary.json'))
print('$round,$path,%d,%d,%.2f' % (s['env_steps'] / s['wall_seconds'], s['updates'] / s['wall_seconds'], s['wall_seconds']))"
  done
done
