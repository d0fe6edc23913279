#!/usr/bin/env bash
# Remote actors end to end between two network namespaces joined by a veth pair (each
# "host" with its own /dev/shm and XDG_RUNTIME_DIR, as tests/src/hosts.rs makes them),
# beside the same run on loopback: replay ratio 0, MountainCar final preset, 20,000
# episodes, 2 actors x 64 envs on the joining host. Needs root. Cleans up on exit.
set -euo pipefail
# Usage: namespaces.sh LAUNCHER OUT_DIR; prints CSV.
L=$(readlink -f "$1"); out=$(readlink -f "$2"); mkdir -p "$out"
export IOX2_LOG_LEVEL=Error
id=$$; a=rlsb-$id-a; b=rlsb-$id-b; va=rvb${id}a; vb=rvb${id}b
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
# host NS RUNTIME_DIR COMMAND...: COMMAND in NS with its own /dev/shm.
host() {
  local ns=$1 dir=$2; shift 2
  XDG_RUNTIME_DIR=$dir ip netns exec "$ns" unshare --ipc --mount --propagation private -- \
    sh -c 'mount -t tmpfs rls-shm /dev/shm && exec "$0" "$@"' "$@"
}
common="--env mountaincar-v1 --preset mountaincar-final --episodes 20000 --validation-episodes 0 --replay-ratio 0 --envs-per-actor 64 --quiet --seed 1"
echo "round,path,env_steps_per_s,updates_per_s,wall_s"
for round in 1 2 3; do
  for path in loopback-tcp veth-tcp veth-quic; do
    run="$out/r$round-$path"; rm -rf "$run"
    port=$((19900 + round * 10 + ${#path}))
    case $path in
      loopback-tcp) learner_at=(env); joiner_at=(env); endpoint=tcp/127.0.0.1:$port; beyond= ;;
      veth-tcp) learner_at=(host $a "$rt/a"); joiner_at=(host $b "$rt/b"); endpoint=tcp/10.251.7.1:$port; beyond=--listen-beyond-loopback ;;
      veth-quic) learner_at=(host $a "$rt/a"); joiner_at=(host $b "$rt/b"); endpoint=quic/10.251.7.1:$port; beyond=--listen-beyond-loopback ;;
    esac
    "${learner_at[@]}" "$L" --actors 0 --remote-actors 2 --listen "$endpoint" $beyond $common --run-dir "$run" > /dev/null 2> "$run.log" &
    learner=$!
    while [ ! -f "$run/join.toml" ]; do sleep 0.05; done
    "${joiner_at[@]}" "$L" join "$run/join.toml" --actors 2 2> "$run.joiner.log" &
    joiner=$!
    wait "$learner"; wait "$joiner" || true
    python3 -c "
import json
s = json.load(open('$run/summary.json'))
print('$round,$path,%d,%d,%.2f' % (s['env_steps'] / s['wall_seconds'], s['updates'] / s['wall_seconds'], s['wall_seconds']))"
  done
done
