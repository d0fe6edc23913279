"""Whether any network our runs validated scores the dissertation's test agent's pair.

Section 4.5 gives each final temperature agent a control and a preheating score on the
standard scenario (V4.0 53% / 68%, V4.1 58% / 52%, SPEC.md) and a margin of "up to ±2%"
on them. Every run validates its network every 50 episodes on 100 greedy episodes of the
standard scenario (`validation.csv`: `control_score`, `preheat_score`), so the runs under
a results folder say how often a network, at any point of training, scores both at once.
A seed fixes a run, so experiments that share runs hold the same validations more than
once (and a longer run those of the shorter one it extends); each run is read once, a
run being another's repeat when its validations (episode, return and scores) are the
first of the other's. For each env it prints the distinct runs and validations read
(runs at the final preset's learning rate, 2.5e-4, of any reading or algorithm), how
many validations score both published values, how many come within the margin of both,
and the best few of those:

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
FIELDS = ["episode", "mean_reward", "control_score", "preheat_score"]


def runs(root):
    """(env, run, validation rows) of every run under `root` at the final learning rate,
    each row its `FIELDS` to 9 digits (a rerun on another thread count may move the last
    bits of a mean, docs/results gap 2's asymptote)."""
    for folder, dirs, files in os.walk(root):
        dirs.sort()
        if "validation.csv" not in files or "config.toml" not in files:
            continue
        config = tomllib.load(open(os.path.join(folder, "config.toml"), "rb"))
        if config["env"] in PUBLISHED and config["learner"]["learning_rate"] == FINAL_LEARNING_RATE:
            rows = csv.DictReader(open(os.path.join(folder, "validation.csv")))
            keys = tuple(tuple(f"{float(r[k]):.9g}" for k in FIELDS) for r in rows)
            yield config["env"], os.path.relpath(folder, root), keys


def distinct(found):
    """The runs of `found` that are neither another's repeat nor a shorter run it extends."""
    kept = []
    for env, run, keys in sorted(found, key=lambda f: -len(f[2])):
        if not any(e == env and other[: len(keys)] == keys for e, _, other in kept):
            kept.append((env, run, keys))
    return kept


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", help="a folder of experiments (docs/results)")
    args = parser.parse_args()
    found = distinct(runs(args.root))
    if not found:
        sys.exit(f"no temperature run at the final learning rate under {args.root}")
    writer = csv.writer(sys.stdout)
    writer.writerow(["env", "runs", "validations", "both_published", "both_within_margin", "best_within_margin"])
    for env, (control, preheat) in PUBLISHED.items():
        kept = [(run, keys) for e, run, keys in found if e == env]
        rows = [(run, int(k[0]), float(k[2]), float(k[3])) for run, keys in kept for k in keys]
        both = [v for v in rows if v[2] >= control and v[3] >= preheat]
        near = [v for v in rows if v[2] >= control - MARGIN and v[3] >= preheat - MARGIN]
        near.sort(key=lambda v: -(v[2] - control) - (v[3] - preheat))
        best = "; ".join(f"{v[0]} at {v[1]}: {100 * v[2]:.1f}% / {100 * v[3]:.1f}%" for v in near[:SHOWN])
        writer.writerow([env, len(kept), len(rows), len(both), len(near), best])


if __name__ == "__main__":
    main()
