#!/usr/bin/env python3
"""Where in the switch interval the band is held and where it is lost: docs/results/README.md,
gap 2, "Where the band is lost".

For each agent (a temperature run directory, played greedily in its own env, or `planner`
for the reference planner of SPEC's V4.1 reward), the standard scenario's steps of
`--episodes` episodes (`launcher rollout`, the same episode seeds for every agent) by the
countdown the step was taken at (24: the first step after a switch, 1: the switch step):
the share whose new inside temperature is within 0.5 of the target in force (the control
score's count, SPEC.md "Metrics"), and on the switch step the share within 0.5 and 1 of
the new target (the preheating scores), and the share that missed the band by at most
another 0.5 (a near miss). Also
split by the size of the coming jump, |next target - target|, above `--jump` or at most
it, since preheating a larger jump cannot stay in the old band.

One CSV row per agent, countdown and jump class onto stdout; with `--summary FILE`, one
row per agent and one per configuration (the mean over its seeds' agents, a seed being a
`seed-N` directory) of the control share, the share in four parts of the interval
(countdown 24-21, 20-13, 12-5, 4-1), the near misses while holding (20-13) and the
preheating scores:

    python3 bench/band_by_countdown.py --launcher target/release/launcher --episodes 100 \
        --summary SUMMARY.csv planner runs/experiments/NAME/LABEL/seed-* ... > COUNTDOWN.csv
"""

import argparse
import csv
import statistics
import sys
from collections import defaultdict
from pathlib import Path

from rollout import greedy_steps, policy_steps, trained_env

# SPEC.md: the observation's order (inside, outside now, outside next, target, next
# target, countdown, heater, cooler, window), the band's half-width, the 1° preheating band.
INSIDE, TARGET, NEXT_TARGET, COUNTDOWN = 0, 3, 4, 5
BAND, BAND_1DEG = 0.5, 1.0
# A jump of at most twice the band leaves the two targets' bands overlapping, so an agent
# can preheat without leaving the old band; a larger one cannot.
SMALL_JUMP = 2 * BAND
INTERVAL = 24
# The interval's parts, as the planner's profile draws them: back in the band a step or
# two after a switch (24-21), holding it (20-13), leaving it toward the next target
# (12-5), and the last steps before the switch (4-1).
PARTS = [(24, 21), (20, 13), (12, 5), (4, 1)]


def steps_of(launcher, agent, episodes):
    if agent == "planner":
        return policy_steps(launcher, "planner", "tempreg-v4.1", "standard", episodes)
    env = trained_env(agent)
    # The temperature envs differ only in their rewards (SPEC.md): the same observations,
    # dynamics and scenarios, and the counts read temperatures and targets alone.
    if env not in ("tempreg-v4.0", "tempreg-v4.1", "tempreg-v4.2"):
        sys.exit(f"{agent} was trained on {env}; this reads the temperature task's standard scenario")
    return greedy_steps(launcher, agent, "standard", episodes)


def tally(steps, jump):
    """counts[(countdown, large_jump)] = [steps, in band, preheated 0.5, preheated 1°,
    missed the band by at most 0.5 more]."""
    counts = defaultdict(lambda: [0, 0, 0, 0, 0])
    for step in steps:
        obs, after = step["obs"], step["next_obs"][INSIDE]
        countdown = int(obs[COUNTDOWN])
        if not 1 <= countdown <= INTERVAL:
            sys.exit(f"countdown {countdown} outside 1..{INTERVAL}: not the standard scenario")
        large = abs(obs[NEXT_TARGET] - obs[TARGET]) > jump
        row = counts[(countdown, large)]
        row[0] += 1
        row[1] += abs(after - obs[TARGET]) <= BAND
        row[4] += BAND < abs(after - obs[TARGET]) <= BAND_1DEG
        if countdown == 1:
            row[2] += abs(after - obs[NEXT_TARGET]) <= BAND
            row[3] += abs(after - obs[NEXT_TARGET]) <= BAND_1DEG
    return counts


def share(part, whole):
    return part / whole if whole else float("nan")


def summary(counts):
    """The control share, its share in each part of the interval, and the preheating scores."""
    def band_share(rows):
        return share(sum(r[1] for r in rows), sum(r[0] for r in rows))
    def part(high, low):
        return [row for (c, _), row in counts.items() if low <= c <= high]
    switches = part(1, 1)
    n = sum(r[0] for r in switches)
    holding = part(*PARTS[1])
    return [
        band_share(list(counts.values())),
        *(band_share(part(high, low)) for high, low in PARTS),
        share(sum(r[4] for r in holding), sum(r[0] for r in holding)),
        share(sum(r[2] for r in switches), n),
        share(sum(r[3] for r in switches), n),
    ]


def configuration(agent):
    """The configuration an agent's run belongs to: the directory above `seed-N`."""
    path = Path(agent)
    return str(path.parent) if path.name.startswith("seed-") else agent


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--launcher", default="target/release/launcher")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--jump", type=float, default=SMALL_JUMP, help="a large jump, in degrees")
    parser.add_argument("--summary", help="CSV file of the per-agent and per-configuration summary")
    parser.add_argument("agents", nargs="+", help="run directories, or planner")
    args = parser.parse_args()
    out = csv.writer(sys.stdout)
    out.writerow(["agent", "countdown", "large_jump", "steps", "in_band", "near_miss", "preheated", "preheated_1deg"])
    summaries = {}
    for agent in args.agents:
        counts = tally(steps_of(args.launcher, agent, args.episodes), args.jump)
        for (countdown, large), (n, band, heated, heated_1, near) in sorted(
            counts.items(), key=lambda kv: (-kv[0][0], kv[0][1])
        ):
            switch = countdown == 1
            out.writerow([agent, countdown, int(large), n, f"{share(band, n):.4f}", f"{share(near, n):.4f}",
                          f"{share(heated, n):.4f}" if switch else "",
                          f"{share(heated_1, n):.4f}" if switch else ""])
        summaries[agent] = summary(counts)
        print(f"{agent}: " + " ".join(f"{v:.3f}" for v in summaries[agent]), file=sys.stderr)
    if args.summary:
        groups = defaultdict(list)
        for agent, values in summaries.items():
            groups[configuration(agent)].append(values)
        with open(args.summary, "w", newline="") as file:
            writer = csv.writer(file)
            parts = [f"countdown_{high}_{low}" for high, low in PARTS]
            writer.writerow(["agent", "agents", "control", *parts, "holding_near_miss", "preheated",
                             "preheated_1deg"])
            for agent, values in summaries.items():
                writer.writerow([agent, 1, *(f"{v:.4f}" for v in values)])
            for name, rows in groups.items():
                if len(rows) > 1:
                    means = [statistics.mean(column) for column in zip(*rows)]
                    writer.writerow([name, len(rows), *(f"{v:.4f}" for v in means)])


if __name__ == "__main__":
    main()
