"""What the temperature analyses of bench/ share: a trained run's greedy episodes, step by
step, as `launcher rollout --model RUN` prints them (one JSON object per step: obs, action,
reward, next_obs; its episode seeds are rollout's, not `eval`'s)."""

import json
import os
import subprocess
import tomllib


def trained_env(run):
    """The env a run directory was trained on (its config.toml)."""
    return tomllib.load(open(os.path.join(run, "config.toml"), "rb"))["env"]


def greedy_steps(launcher, run, scenario, episodes):
    """Every step of `episodes` greedy episodes of `run` on `scenario`, in order."""
    out = subprocess.run(
        [launcher, "rollout", "--env", trained_env(run), "--scenario", scenario, "--model", run,
         "--episodes", str(episodes)],
        check=True, capture_output=True, text=True,
    ).stdout
    return [json.loads(line) for line in out.splitlines()]


def policy_steps(launcher, policy, env, scenario, episodes):
    """Every step of `episodes` episodes of the fixed `policy` (`eval --policy`'s names) on
    `env`'s `scenario`, in order, seeded as `greedy_steps`' are."""
    out = subprocess.run(
        [launcher, "rollout", "--env", env, "--scenario", scenario, "--policy", policy,
         "--episodes", str(episodes)],
        check=True, capture_output=True, text=True,
    ).stdout
    return [json.loads(line) for line in out.splitlines()]


def components(action):
    """(heater, cooler, window) of a temperature action, each 0 or 1 (SPEC.md: action
    index = heater * 4 + cooler * 2 + window)."""
    return (action >> 2) & 1, (action >> 1) & 1, action & 1
