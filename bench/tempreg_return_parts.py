"""What a V4.1 return is made of, and what the dissertation's test agent earns under it.

SPEC.md's V4.1 reward ("V4.1 (less guided)") is, per step, an energy term
0.5 * (window - heater - cooler), plus +20 on the step taken at countdown 1 when the new
inside temperature is within 1 of the next target, else minus the distance d to the target
when it is above 0.5. A return is therefore exactly three parts:

    bonus  = 20 * (switches preheated within 1°)  = 20 * switches * preheat_score_1deg
    energy = steps * 0.5 * (window - heater - cooler)           (the component shares)
    band   = -(mean d over the penalised steps) * (penalised steps)

and the penalised steps are the steps out of the band, (1 - control_score) * steps, less
the bonus steps out of it. Every part but the mean distance follows from the test figures
the dissertation publishes for its V4.1 agent (section 4.5: control 58%, "around 90%"
within 1°, heater / cooler / window 34 / 34 / 65%); the mean distance is read from this
project's agents. So the script prints, from greedy `launcher rollout` episodes of each
run on the standard scenario (their seeds are rollout's, not `eval`'s), one CSV row per run
with its parts, checked to add up to its return step by step; then the published agent's
return under SPEC's reward with the mean distance at the runs' smallest, median and
largest and the 1° share at 85, 90 and 95% (the 5 points docs/choices.md "Fidelity" gives
a share the seed estimates in words, as its best possible control scores):

    python3 bench/tempreg_return_parts.py --launcher target/release/launcher \
        --episodes 1000 runs/experiments/NAME/LABEL/seed-*
"""

import argparse
import csv
import os
import statistics
import sys

from rollout import components, greedy_steps, trained_env

# SPEC.md, section "Temperature regulation, version 4": the standard episode and target band.
STEPS = 288
SWITCHES = 12
BAND = 0.5
BONUS = 20.0
# Section 4.5's V4.1 test agent on the standard scenario.
PUBLISHED = {"control_score": 0.58, "heater": 0.34, "cooler": 0.34, "window": 0.65}
PUBLISHED_1DEG = [0.85, 0.9, 0.95]
COUNTDOWN = 5  # the countdown's place in the observation (SPEC.md: the sixth value)
TOLERANCE = 1e-6


def energy_term(heater, cooler, window):
    """V4.1's energy term of a step, or of the component shares of many."""
    return 0.5 * (window - heater - cooler)


def parts(launcher, run, episodes):
    """One run's greedy episodes on the standard scenario, split into the reward's parts."""
    env = trained_env(run)
    if env != "tempreg-v4.1":
        sys.exit(f"{run} was trained on {env}; the parts are V4.1's")
    steps = bonus_steps = penalised = in_band = bonus_in_band = 0
    total = bonus = energy = band = 0.0
    for step in greedy_steps(launcher, run, "standard", episodes):
        term = energy_term(*components(step["action"]))
        rest = step["reward"] - term
        # The distance to the target in force when the action was taken: the reward's d.
        target = step["obs"][3]
        d = abs(step["next_obs"][0] - target)
        steps += 1
        total += step["reward"]
        energy += term
        in_band += d <= BAND
        # The +20 takes the band part's place (SPEC: "Otherwise 0 if d <= 0.5 else -d").
        paid = step["obs"][COUNTDOWN] == 1 and rest > BONUS / 2
        if paid:
            bonus_steps += 1
            bonus_in_band += d <= BAND
            bonus += BONUS
            rest -= BONUS
        elif d > BAND:
            penalised += 1
            band += rest
        expected = 0.0 if paid or d <= BAND else -d
        if abs(rest - expected) > TOLERANCE:
            sys.exit(f"{run}: a step's reward {step['reward']} is not the V4.1 parts' sum")
    if abs(total - (bonus + energy + band)) > TOLERANCE * steps:
        sys.exit(f"{run}: the parts do not add up to the return")
    runs = steps / STEPS  # the episodes
    return {
        "return": total / runs,
        "bonus": bonus / runs,
        "energy": energy / runs,
        "band": band / runs,
        "control_score": in_band / steps,
        "preheat_score_1deg": bonus_steps / (SWITCHES * runs),
        "bonus_steps_in_band": bonus_in_band / max(bonus_steps, 1),
        "penalised_steps": penalised / runs,
        "mean_distance": -band / max(penalised, 1),
    }


def penalised_steps(figures, share_1deg, bonus_in_band):
    """An episode's penalised steps from its test figures: those out of the band, less the
    bonus steps out of it (`bonus_in_band`: the share of bonus steps in the band)."""
    return (1.0 - figures["control_score"]) * STEPS - SWITCHES * share_1deg * (1.0 - bonus_in_band)


def bonus_and_energy(figures, share_1deg):
    """An episode's bonus and energy parts from its test figures."""
    energy = STEPS * energy_term(figures["heater"], figures["cooler"], figures["window"])
    return BONUS * SWITCHES * share_1deg + energy


def published_return(mean_distance, share_1deg, bonus_in_band):
    """The published agent's return under SPEC's V4.1 reward, given a mean distance over
    its penalised steps."""
    return bonus_and_energy(PUBLISHED, share_1deg) - mean_distance * penalised_steps(
        PUBLISHED, share_1deg, bonus_in_band
    )


def reference_distances(path, bonus_in_band):
    """The mean distance of each fixed controller of a references.csv (lab's `[[references]]`)
    on V4.1's standard scenario, from its test figures and return (`mean_training_reward`)."""
    for row in csv.DictReader(open(path)):
        if row["env"] != "tempreg-v4.1" or row["scenario"] != "standard":
            continue
        figures = {k: float(row[k]) for k in PUBLISHED}
        share = float(row["preheat_score_1deg"])
        band = float(row["mean_training_reward"]) - bonus_and_energy(figures, share)
        yield row["policy"], -band / penalised_steps(figures, share, bonus_in_band)


FIELDS = ["return", "bonus", "energy", "band", "control_score", "preheat_score_1deg",
          "bonus_steps_in_band", "penalised_steps", "mean_distance"]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="V4.1 training run directories (model.bin, config.toml)")
    parser.add_argument("--launcher", default="target/release/launcher")
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--references", help="a references.csv whose V4.1 controllers' mean distance "
                        "to print (from their test figures; not used for the published agent)")
    args = parser.parse_args()

    writer = csv.writer(sys.stdout)
    writer.writerow(["configuration", "run", "episodes", *FIELDS])
    measured = []
    for run in args.runs:
        run = run.rstrip("/")
        row = parts(args.launcher, run, args.episodes)
        measured.append(row)
        writer.writerow([os.path.basename(os.path.dirname(run)), os.path.basename(run), args.episodes,
                         *(f"{row[f]:.4f}" for f in FIELDS)])
    distances = sorted(r["mean_distance"] for r in measured)
    overlap = statistics.median(r["bonus_steps_in_band"] for r in measured)
    if args.references:
        for policy, distance in reference_distances(args.references, overlap):
            writer.writerow(["reference", policy, "", "", "", "", "", "", "", "", "", f"{distance:.4f}"])
    for name, distance in [("smallest", distances[0]), ("median", statistics.median(distances)),
                           ("largest", distances[-1])]:
        for share in PUBLISHED_1DEG:
            writer.writerow([
                "published V4.1 agent", f"mean distance {name} {distance:.4f}; 1deg {share:.2f}", "",
                f"{published_return(distance, share, overlap):.4f}", "", "", "", "", "", "", "", "",
            ])


if __name__ == "__main__":
    main()
