"""Writes gymnasium_mountaincar.json: MountainCar trajectories stepped by Gymnasium itself.

The Rust test `envs/tests/gymnasium.rs` replays the same starts and actions and requires
the same f64 states bit for bit. Regenerate with `pip install gymnasium numpy`, then
`python3 gymnasium_mountaincar.py > gymnasium_mountaincar.json`.
"""
import json
import math
import random

import gymnasium
from gymnasium.envs.classic_control.mountain_car import MountainCarEnv

VALLEY = 2 * math.pi / 3
SCENARIOS = {
    "standard": {},
    "force-0.01": {"force": 0.01},
    "force-0.05": {"force": 0.05},
    "force-0.1": {"force": 0.1},
    "steep": {"gravity": 0.00375},
    "extended": {"min_position": -1.2 - VALLEY},
}


def trajectory(scenario, overrides, start, choose, limit):
    """Steps Gymnasium's env from `start` with `choose(t, velocity)` until the goal or `limit`."""
    env = MountainCarEnv()
    for name, value in overrides.items():
        setattr(env, name, value)
    env.reset(seed=0)
    env.state = start
    actions, steps = [], []
    for t in range(limit):
        action = choose(t, env.state[1])
        _, _, terminated, _, _ = env.step(action)
        position, velocity = env.state
        actions.append(action)
        steps.append([repr(float(position)), repr(float(velocity)), bool(terminated)])
        if terminated:
            break
    return {"scenario": scenario, "start": [repr(start[0]), repr(start[1])], "actions": actions, "steps": steps}


def main():
    rng = random.Random(20261213)
    cases = []
    for scenario, overrides in SCENARIOS.items():
        shift = -VALLEY if scenario == "extended" else 0.0
        starts = [(rng.uniform(-0.6, -0.4) + shift, 0.0) for _ in range(3)]
        starts.append((overrides.get("min_position", -1.2) + 0.02, -0.05))  # into the wall
        for start in starts:
            random_actions = [rng.randrange(3) for _ in range(60)]
            cases.append(trajectory(scenario, overrides, start, lambda t, v: random_actions[t], 60))
            cases.append(trajectory(scenario, overrides, start, lambda t, v: 2 if v >= 0 else 0, 400))
    print(json.dumps({"gymnasium": gymnasium.__version__, "cases": cases}))


if __name__ == "__main__":
    main()
