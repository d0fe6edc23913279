"""Whether any network our runs validated scores the dissertation's test agent's pair.

Section 4.5 gives each final temperature agent a control and a preheating score on the
standard scenario (V4.0 53% / 68%, V4.1 58% / 52%, SPEC.md) and a margin of "up to ±2%"
on them. Every run validates its network every 50 episodes on 100 greedy episodes of the
standard scenario (`validation.csv`: `control_score`, `preheat_score`), so the runs under
a results folder say how often a network, at any point of training, scores both at once.
For each env it prints the runs and validations read (runs at the final preset's learning
rate, 2.5e-4, of any reading or algorithm), how many validations score both published
values, how many come within the margin of both, and the best few of those:

    python3 bench/tempreg_validation_reach.py docs/results
"""

import argparse
import csv
import os
import sys
import tomllib

PUBLISHED = {"tempreg-v4.0": (0.53, 0.68), "tempreg-v4.1": (0.58, 0.52)}
MARGIN = 0.02
FINAL_LEARNING_RATE = 0.00025
SHOWN = 3


def validations(root):
    """(env, run, episode, control, preheating) of every validation under `root` whose run
    trained at the final learning rate."""
    for folder, _, files in os.walk(root):
        if "validation.csv" not in files or "config.toml" not in files:
            continue
        config = tomllib.load(open(os.path.join(folder, "config.toml"), "rb"))
        if config["env"] not in PUBLISHED or config["learner"]["learning_rate"] != FINAL_LEARNING_RATE:
            continue
        run = os.path.relpath(folder, root)
        for row in csv.DictReader(open(os.path.join(folder, "validation.csv"))):
            yield config["env"], run, int(row["episode"]), float(row["control_score"]), float(row["preheat_score"])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", help="a folder of experiments (docs/results)")
    args = parser.parse_args()
    found = list(validations(args.root))
    if not found:
        sys.exit(f"no temperature run at the final learning rate under {args.root}")
    writer = csv.writer(sys.stdout)
    writer.writerow(["env", "runs", "validations", "both_published", "both_within_margin", "best_within_margin"])
    for env, (control, preheat) in PUBLISHED.items():
        rows = [v for v in found if v[0] == env]
        both = [v for v in rows if v[3] >= control and v[4] >= preheat]
        near = [v for v in rows if v[3] >= control - MARGIN and v[4] >= preheat - MARGIN]
        near.sort(key=lambda v: -(v[3] - control) - (v[4] - preheat))
        best = "; ".join(f"{v[1]} at {v[2]}: {100 * v[3]:.1f}% / {100 * v[4]:.1f}%" for v in near[:SHOWN])
        writer.writerow([env, len({v[1] for v in rows}), len(rows), len(both), len(near), best])


if __name__ == "__main__":
    main()
