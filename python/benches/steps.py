"""Env steps per second from Python: rlshape_envs single and vectorised (stepped in Rust)
against Gymnasium's MountainCar-v0 (single, and its SyncVectorEnv), random actions drawn
beforehand. Prints one JSON line per case; docs/perf/README.md records a run.

Usage: python python/benches/steps.py [--repeats N] (with rlshape_envs installed)
"""

import json
import sys
import time

import gymnasium as gym
import numpy as np

import rlshape_envs

STEPS = 200_000


def single(make):
    env = make()
    env.reset(seed=0)
    actions = np.random.default_rng(0).integers(0, 3, size=STEPS)
    started = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(int(action))
        if terminated or truncated:
            env.reset()
    return STEPS / (time.perf_counter() - started)


def vector(make, copies):
    env = make(copies)
    env.reset(seed=0)
    actions = np.random.default_rng(0).integers(0, 3, size=(STEPS // copies, copies))
    started = time.perf_counter()
    for row in actions:
        env.step(row)
    return STEPS / (time.perf_counter() - started)


CASES = {
    "rlshape MCV1, gymnasium.make": lambda: single(lambda: gym.make("rlshape/MountainCar-MCV1-v0")),
    "Gymnasium MountainCar-v0, gymnasium.make": lambda: single(lambda: gym.make("MountainCar-v0")),
    "rlshape MCV1, vector of 64 (Rust)": lambda: vector(
        lambda n: rlshape_envs.vector_env("rlshape/MountainCar-MCV1-v0", n), 64
    ),
    "Gymnasium MountainCar-v0, SyncVectorEnv of 64": lambda: vector(
        lambda n: gym.make_vec("MountainCar-v0", num_envs=n, vectorization_mode="sync"), 64
    ),
}

repeats = int(sys.argv[sys.argv.index("--repeats") + 1]) if "--repeats" in sys.argv else 3
results = {name: [] for name in CASES}
for _ in range(repeats):  # interleaved, so drift hits every case alike
    for name, case in CASES.items():
        results[name].append(case())
for name, rates in results.items():
    print(json.dumps({"case": name, "median_steps_per_second": float(np.median(rates)), "runs": rates}))
