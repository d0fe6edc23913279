#!/usr/bin/env python3
"""The share of a run's target-network rows that the learner reads back instead of
computing (learner/src/target_cache.rs), for each preset, by simulating its replay:
one transition in and one uniform minibatch out per update (replay ratio 1, updates from
the first full batch), the target network replaced every `target every` updates, a
slot's values kept from the first time it is sampled under a network until that network
is replaced or a new transition takes the slot. PER samples otherwise (by priority),
which this does not model.

    target/python-venv/bin/python3 bench/target_cache_hits.py   # numpy (the tests' venv has it); a line per preset
"""
import numpy as np

# name: memory, batch, target every, env steps of a run: 1500 episodes of 288 steps for
# the temperature task; MountainCar's episodes end at the goal, so its counts are the
# middle of its runs' own (the last rows of the validation.csv files under
# docs/results/algorithms-mountaincar/ddqn, 242k-268k, and
# docs/results/final-mountaincar/mcv1, 267k-292k).
PRESETS = {
    "tempreg-base": (28_800, 128, 1_440, 1500 * 288),
    "tempreg-final": (57_600, 256, 14_400, 1500 * 288),
    "mountaincar-base": (20_000, 128, 1_000, 255_000),
    "mountaincar-final": (100_000, 512, 1_000, 280_000),
}


def kept_share(memory, batch, target_every, steps, seed=1):
    rng = np.random.default_rng(seed)
    computed_with = np.full(memory, -1, dtype=np.int64)
    network = updates = length = 0
    read_back = total = 0
    for step in range(steps):
        slot = step % memory
        computed_with[slot] = -1
        length = min(length + 1, memory)
        if length < batch:
            continue
        rows = rng.integers(0, length, batch)
        kept = computed_with[rows] == network
        read_back += int(kept.sum())
        total += batch
        computed_with[rows] = network
        updates += 1
        if updates % target_every == 0:
            network += 1
    return read_back / total


if __name__ == "__main__":
    for name, (memory, batch, target_every, steps) in PRESETS.items():
        share = kept_share(memory, batch, target_every, steps)
        print(f"{name}: memory {memory}, batch {batch}, target every {target_every}, "
              f"{steps} env steps: {100 * share:.1f}% of target rows read back")
