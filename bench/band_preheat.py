#!/usr/bin/env python3
"""The band against preheating, agent by agent: docs/results/README.md, "Band and
preheating trade off, and the target network's rules add nothing to the two".

For each experiment directory, every configuration's final agents on the V4.1 standard
scenario (`generalization-seeds.csv`: the mean over its seeds of each seed's final agent,
1000 test episodes each): the control score, preheating within ±0.5° and ±1°, and each
added to the control score (the published agent: 58 + 52, with "around 90%" within 1°,
section 4.5; the planner of SPEC's V4.1 reward 65.5 + 3.3 and 91.0 within 1°,
`final-tempreg/references.csv`). One CSV row per configuration, sorted by control score.

    python3 bench/band_preheat.py EXPERIMENT_DIR...
"""

import csv
import sys
from pathlib import Path


def rows(experiment: Path):
    path = experiment / "generalization-seeds.csv"
    if not path.is_file():
        sys.exit(f"{experiment}: no generalization-seeds.csv")
    for row in csv.DictReader(path.open()):
        if (row["env"], row["agent"], row["scenario"]) == ("tempreg-v4.1", "final", "standard"):
            yield experiment.name, row


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    found = [found for experiment in sys.argv[1:] for found in rows(Path(experiment))]
    if not found:
        sys.exit("no V4.1 standard-scenario tests of final agents in these experiments")
    print("experiment,label,seeds,control,preheat,preheat_1deg,control_plus_preheat,control_plus_1deg")
    for name, row in sorted(found, key=lambda found: float(found[1]["control_score_mean"])):
        control, preheat = float(row["control_score_mean"]), float(row["preheat_score_mean"])
        within_1 = float(row["preheat_score_1deg_mean"])
        print(
            f"{name},{row['label']},{row['seeds']},{control:.3f},{preheat:.3f},{within_1:.3f},"
            f"{control + preheat:.3f},{control + within_1:.3f}"
        )


if __name__ == "__main__":
    main()
