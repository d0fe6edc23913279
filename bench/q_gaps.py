#!/usr/bin/env python3
"""How far apart a trained network's Q-values are on its own greedy states, beside the
planner's values on the planner's states (`cargo run --release -p actor --example
action_gaps`): docs/results/README.md, "Can the network hold the planner's policy".

For each temperature run (a trained or imitated one), `launcher rollout --model RUN_DIR`
plays N greedy standard-scenario episodes (seeds 0..N-1) and prints the network's Q-values
of every step. One CSV row per run on stdout: the median gap between the best and the
second-best Q-value at the steps whose countdown shows 1 (where V4.1 pays its +20) and at
the others, the share of those others under 0.1 and 0.5, the mean and standard
deviation of the best Q-value across the steps, and how far the network's value of the
action it took is off the discounted return (γ 0.99) that followed, over the steps at
least 200 before the episode's end (so that the return's cut-off weighs under γ^200,
0.13, of the value beyond it): the mean and the root mean square of Q − return; and
beside them the control score of `launcher eval --model RUN_DIR --episodes M`.

    python3 bench/q_gaps.py [--episodes N] [--control-episodes M] [--launcher PATH] RUN_DIR...
"""

import argparse
import csv
import json
import statistics
import subprocess
import sys

COUNTDOWN = 5  # the observation's countdown entry (envs/src/tempreg.rs, OBS_COUNTDOWN)
GAMMA = 0.99  # SPEC's discount (runtime/src/config.rs, GAMMA)
AHEAD = 200  # steps of return each compared value has after it


def control_of(launcher, run, episodes):
    command = [launcher, "eval", "--model", run, "--episodes", str(episodes), "--json"]
    return json.loads(subprocess.run(command, check=True, capture_output=True, text=True).stdout)[
        "control_score"
    ]


def gaps_of(launcher, run, episodes):
    command = [launcher, "rollout", "--env", "tempreg-v4.1", "--model", run, "--episodes", str(episodes)]
    lines = subprocess.run(command, check=True, capture_output=True, text=True).stdout.splitlines()
    at_bonus, elsewhere, best, errors = [], [], [], []
    episode = []
    for line in lines:
        step = json.loads(line)
        q = sorted(step["q"], reverse=True)
        gap = q[0] - q[1]
        (at_bonus if step["obs"][COUNTDOWN] == 1.0 else elsewhere).append(gap)
        best.append(q[0])
        episode.append(step)
        if step["terminated"] or step["truncated"]:
            errors.extend(value_errors(episode))
            episode = []
    if not elsewhere or not at_bonus:
        sys.exit(f"{run}: no steps with and without countdown 1 in {episodes} episodes")
    return {
        "run": run,
        "steps": len(lines),
        "median_gap_at_countdown_1": statistics.median(at_bonus),
        "median_gap_elsewhere": statistics.median(elsewhere),
        "share_under_0.1": sum(g < 0.1 for g in elsewhere) / len(elsewhere),
        "share_under_0.5": sum(g < 0.5 for g in elsewhere) / len(elsewhere),
        "best_q_mean": statistics.fmean(best),
        "best_q_std": statistics.pstdev(best),
        "q_minus_return_mean": statistics.fmean(errors),
        "q_minus_return_rms": statistics.fmean(e * e for e in errors) ** 0.5,
    }


def value_errors(episode):
    """Q of the action taken less the discounted return after it, at the steps with at
    least AHEAD steps after them."""
    returns, following = [], 0.0
    for step in reversed(episode):
        following = step["reward"] + GAMMA * following
        returns.append(following)
    returns.reverse()
    return [step["q"][step["action"]] - g for step, g in zip(episode[: len(episode) - AHEAD], returns)]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", metavar="RUN_DIR")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--control-episodes", type=int, default=200)
    parser.add_argument("--launcher", default="target/release/launcher")
    args = parser.parse_args()
    rows = [
        gaps_of(args.launcher, run, args.episodes)
        | {"control_score": control_of(args.launcher, run, args.control_episodes)}
        for run in args.runs
    ]
    out = csv.DictWriter(sys.stdout, fieldnames=list(rows[0]), lineterminator="\n")
    out.writeheader()
    for row in rows:
        out.writerow({k: f"{v:.4g}" if isinstance(v, float) else v for k, v in row.items()})


if __name__ == "__main__":
    main()
