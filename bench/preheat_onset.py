#!/usr/bin/env python3
"""When each temperature run starts to preheat, counted in episodes and in the target
network's copies before it: docs/results/README.md, "The +20 waits for the target copies".

For each configuration directory of an experiment (its seed-N/ runs, each with
config.toml and validation.csv), the first validation at which the preheating score
(±0.5°, the share of switches met) reaches THRESHOLD; then the hard copies the learner had
made by then (its `updates` over `learner.target_update`; with Polyak-averaged targets,
over their horizon `target_update / target_tau`), and those copies times
`n_step`: how many env steps back bootstrapped targets can have carried the +20 paid at
countdown 1, if each copy passes back one transition's span. One line per configuration:
its seeds' onset episodes and copies, the medians, and each seed's preheating at its last
validation. Only finished runs (with their summary.json) count. A seed that never
reaches the threshold shows `-` and is left out of the medians.

    python3 bench/preheat_onset.py [--threshold 0.15] CONFIGURATION_DIR...
"""

import argparse
import csv
import statistics
import sys
import tomllib
from pathlib import Path


def onset(run: Path, threshold: float):
    """(onset episode, copies before it, n_step, last preheating) of one seed's run."""
    config = tomllib.loads((run / "config.toml").read_text())
    learner = config["learner"]
    # A hard copy's interval, or a Polyak average's horizon: 1/τ target updates.
    interval = learner["target_update"] / learner.get("target_tau", 1.0)
    rows = list(csv.DictReader((run / "validation.csv").open()))
    if not rows:
        sys.exit(f"{run}: no validation rows")
    first = next((r for r in rows if float(r["preheat_score"]) >= threshold), None)
    episode = int(first["episode"]) if first else None
    copies = int(int(first["updates"]) // interval) if first else None
    return episode, copies, int(config["n_step"]), float(rows[-1]["preheat_score"])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threshold", type=float, default=0.15)
    parser.add_argument("configurations", nargs="+", type=Path)
    args = parser.parse_args()
    print("configuration,seeds,onset_episodes,copies_before,median_episode,median_copies,"
          "median_steps_back,last_preheat")
    for directory in args.configurations:
        finished = (p for p in directory.glob("seed-*") if (p / "summary.json").is_file())
        runs = sorted(finished, key=lambda p: int(p.name.removeprefix("seed-")))
        if not runs:
            sys.exit(f"{directory}: no finished seed-N runs (each has its summary.json)")
        found = [onset(run, args.threshold) for run in runs]
        reached = [(e, c, n) for e, c, n, _ in found if e is not None]
        show = lambda values: " ".join("-" if v is None else str(v) for v in values)
        median = lambda values: statistics.median(values) if values else "-"
        print(",".join([
            str(directory),
            str(len(runs)),
            show(e for e, *_ in found),
            show(c for _, c, *_ in found),
            str(median([e for e, _, _ in reached])),
            str(median([c for _, c, _ in reached])),
            str(median([c * n for _, c, n in reached])),
            " ".join(f"{p:.2f}" for *_, p in found),
        ]))


if __name__ == "__main__":
    main()
