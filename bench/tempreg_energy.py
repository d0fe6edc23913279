"""Where a temperature agent's energy goes: its heater and cooler steps against the open window.

V4.1's reward pays -0.5 per heater or cooler step and +0.5 per step with the window open
(SPEC.md, "V4.1 (less guided)"), so a step that runs the heater with the window open while
the outside is colder than the inside (or the cooler while it is warmer) earns the same
energy term as a step with neither: the window works against the component and the two
terms cancel. The dissertation expects it (section 4.5: "as the window is given a
positive reward, the agent may learn to use it in conjunction with the heater or cooler
to mitigate the penalty"). This script measures how much of an agent's energy per step
(0.5 * (heater + cooler), SPEC's metric) is spent on such steps.

For each run directory and scenario it runs `launcher rollout --model RUN --scenario S
--episodes N` (greedy episodes; their seeds are rollout's, not `eval`'s, so the shares
differ from the test's by sampling) and prints one CSV row per run and scenario, then one
per experiment configuration and scenario with the mean and standard deviation across
its runs (the run directory's parent names the configuration):

    python3 bench/tempreg_energy.py --launcher target/release/launcher \
        --episodes 1000 runs/experiments/NAME/LABEL/seed-*
"""

import argparse
import csv
import os
import statistics
import sys

from rollout import components, greedy_steps

SCENARIOS = ["standard", "switch-12", "switch-144", "hot", "small-changes", "fast-small"]
FIELDS = ["heater", "cooler", "window", "energy_per_step", "energy_against_window"]


def measure(launcher, run, scenario, episodes):
    """The shares of one run's greedy episodes on one scenario."""
    steps = heater = cooler = window = against = 0
    for step in greedy_steps(launcher, run, scenario, episodes):
        inside, outside = step["obs"][0], step["obs"][1]
        h, c, w = components(step["action"])
        steps += 1
        heater += h
        cooler += c
        window += w
        if w and ((h and outside < inside) or (c and outside > inside)):
            against += h + c
    return {
        "heater": heater / steps,
        "cooler": cooler / steps,
        "window": window / steps,
        "energy_per_step": 0.5 * (heater + cooler) / steps,
        "energy_against_window": 0.5 * against / steps,
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="training run directories (model.bin, config.toml)")
    parser.add_argument("--launcher", default="target/release/launcher")
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--scenarios", default=",".join(SCENARIOS), help="comma separated")
    args = parser.parse_args()

    writer = csv.writer(sys.stdout)
    writer.writerow(["configuration", "run", "scenario", "episodes", *FIELDS])
    by_configuration = {}
    for run in args.runs:
        run = run.rstrip("/")
        configuration = os.path.basename(os.path.dirname(run))
        for scenario in args.scenarios.split(","):
            shares = measure(args.launcher, run, scenario, args.episodes)
            writer.writerow([configuration, os.path.basename(run), scenario, args.episodes,
                             *(f"{shares[f]:.4f}" for f in FIELDS)])
            by_configuration.setdefault((configuration, scenario), []).append(shares)
    for (configuration, scenario), runs in by_configuration.items():
        means = [f"{statistics.mean(r[f] for r in runs):.4f}" for f in FIELDS]
        stds = [f"{statistics.stdev(r[f] for r in runs):.4f}" if len(runs) > 1 else "" for f in FIELDS]
        writer.writerow([configuration, f"mean of {len(runs)}", scenario, args.episodes, *means])
        writer.writerow([configuration, f"std of {len(runs)}", scenario, args.episodes, *stds])


if __name__ == "__main__":
    main()
