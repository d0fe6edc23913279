"""One table of `runtime/examples/reward_freedom.rs`'s lines: per env, scenario, ε and
quantity (a component's use, energy, the control or a preheating score), the published
figure (SPEC.md, section 4.5's results), the agents' mean and standard deviation over
their seeds (each run directory `.../LABEL/seed-N` one agent of
the configuration LABEL), the planner's choice on the agents' own states and the range
the reward leaves there (means over the agents), the same for the planner's own
episodes, and the agents' share of steps off the plan.

    python3 bench/reward_freedom_summary.py FREEDOM.csv > SUMMARY.csv
    python3 bench/reward_freedom_summary.py --per-agent FILE FREEDOM.csv...

With `--per-agent FILE`, in place of the table, one row per agent (of all the files) of
the standard scenario: its test's preheating scores (the run's test of 1000 episodes,
docs/results/EXPERIMENT/LABEL/generalization/seed-N-standard.json for the run directory
.../EXPERIMENT/LABEL/seed-N) beside how far below the plan's best its actions fall at
each part of the switch interval (`regret_countdown_…`) and the share of switch steps
that gave up a +20 still in reach (`bonus_forfeited_at_countdown_1`), and the
correlation of each with the ±1° score over the agents of each env.
"""

import argparse
import csv
import json
import os
import statistics
import sys
from collections import defaultdict

# SPEC.md, "Dissertation's results": control and preheating scores, heater / cooler /
# window shares and energy per step.
PUBLISHED = {
    ("tempreg-v4.0", "standard"): {"control": 0.53, "preheat": 0.68, "preheat_1deg": 0.90,
                                   "heater": 0.33, "cooler": 0.33, "window": 0.48, "energy": 0.33},
    ("tempreg-v4.1", "standard"): {"control": 0.58, "preheat": 0.52, "preheat_1deg": 0.90,
                                   "heater": 0.34, "cooler": 0.34, "window": 0.65, "energy": 0.34},
    ("tempreg-v4.0", "switch-12"): {"control": 0.15, "preheat": 0.53, "energy": 0.41},
    ("tempreg-v4.1", "switch-12"): {"control": 0.26, "preheat": 0.43, "energy": 0.37},
    ("tempreg-v4.0", "switch-144"): {"control": 0.26, "preheat": 0.75, "energy": 0.57},
    ("tempreg-v4.1", "switch-144"): {"control": 0.24, "preheat": 0.50, "energy": 0.56},
    ("tempreg-v4.0", "hot"): {"control": 0.33, "preheat": 0.53, "heater": 0.30, "cooler": 0.26, "window": 0.60},
    ("tempreg-v4.1", "hot"): {"control": 0.20, "preheat": 0.20, "heater": 0.29, "cooler": 0.37, "window": 0.76},
    ("tempreg-v4.0", "small-changes"): {"control": 0.61, "preheat": 0.72, "energy": 0.27},
    ("tempreg-v4.1", "small-changes"): {"control": 0.72, "preheat": 0.67, "energy": 0.26},
    ("tempreg-v4.0", "fast-small"): {"control": 0.32, "preheat": 0.51,
                                     "heater": 0.20, "cooler": 0.29, "window": 0.41, "energy": 0.25},
    ("tempreg-v4.1", "fast-small"): {"control": 0.59, "preheat": 0.66,
                                     "heater": 0.22, "cooler": 0.18, "window": 0.42, "energy": 0.21},
}


def run_of(model):
    """The run directory of a model: `RUN` itself, or the `RUN` of `RUN/best.bin`."""
    model = model.rstrip("/")
    return os.path.dirname(model) if model.endswith(".bin") else model


def label_of(actor):
    """The configuration of a run directory `.../LABEL/seed-N`; `LABEL-best` for one of
    its other models (`.../LABEL/seed-N/best.bin`); `LABEL-ensemble-of-K` for an
    `ensemble:M+M...` of K of them and `LABEL-mean-weights-of-K` for a `mean-weights:`
    one, with `-one-run` before it where every member is a model of one run. Each counts
    as one agent."""
    for prefix in ("ensemble:", "mean-weights:"):
        if actor.startswith(prefix):
            members = actor.removeprefix(prefix).split("+")
            one_run = "-one-run" if len({run_of(m) for m in members}) == 1 else ""
            return f"{label_of(run_of(members[0]))}{one_run}-{prefix[:-1]}-of-{len(members)}"
    model = actor.rstrip("/")
    if model.endswith(".bin"):
        return f"{label_of(run_of(model))}-{os.path.basename(model).removesuffix('.bin')}"
    return model.split("/")[-2]


def mean(values):
    return statistics.fmean(values) if values else None


def std(values):
    return statistics.stdev(values) if len(values) > 1 else None


# The lines that count the standard scenario's switch interval by part, not a component.
BY_COUNTDOWN = ["regret_countdown_1", "regret_countdown_2_4", "regret_countdown_5_8", "regret_countdown_9_on",
           "bonus_forfeited_at_countdown_1"]


def per_agent(lines, out_path):
    """The standard scenario's rows per agent, and each one's correlation with the ±1° score."""
    regrets = defaultdict(dict)
    for line in lines:
        if (line["scenario"] == "standard" and line["quantity"] in BY_COUNTDOWN
                and not line["actor"].startswith(("planner:", "ensemble:", "mean-weights:"))
                and not line["actor"].endswith(".bin")):
            regrets[(line["actor"], line["env"])][line["quantity"]] = float(line["agent"])
    rows = []
    for (actor, env), by in sorted(regrets.items()):
        parts = actor.rstrip("/").split("/")
        experiment, label, seed = parts[-3], parts[-2], parts[-1]
        test = os.path.join("docs/results", experiment, label, "generalization", f"{seed}-standard.json")
        with open(test) as f:
            scores = json.load(f)
        rows.append([experiment, label, seed, env, scores["preheat_score_1deg"], scores["preheat_score"]]
                    + [by[r] for r in BY_COUNTDOWN])
    with open(out_path, "w", newline="") as f:
        out = csv.writer(f, lineterminator="\n")
        out.writerow(["experiment", "config", "seed", "env", "preheat_score_1deg", "preheat_score"] + BY_COUNTDOWN)
        for row in rows:
            out.writerow(row[:4] + [f"{v:.4f}" for v in row[4:]])
        for env in sorted({row[3] for row in rows}):
            of_env = [row for row in rows if row[3] == env]
            if len(of_env) > 2:
                share = [row[4] for row in of_env]
                out.writerow(["correlation with preheat_score_1deg", f"{len(of_env)} agents", "", env, "", ""]
                             + [correlation(share, [row[6 + i] for row in of_env]) for i in range(len(BY_COUNTDOWN))])


def correlation(xs, ys):
    """Pearson's r as text, or empty where either side is constant."""
    try:
        return f"{statistics.correlation(xs, ys):.3f}"
    except statistics.StatisticsError:
        return ""


def main(path):
    agents = defaultdict(list)
    planner = {}
    off = defaultdict(list)
    with open(path, newline="") as f:
        lines = list(csv.DictReader(f))
    for line in lines:
        key = (line["env"], line["scenario"], line["epsilon"])
        if line["quantity"] in BY_COUNTDOWN:
            continue
        if line["actor"].startswith("planner:"):
            if line["quantity"] != "off_the_plan":
                planner[key + (line["quantity"],)] = line
            continue
        label = label_of(line["actor"])
        if line["quantity"] == "off_the_plan":
            off[(label,) + key].append(float(line["agent"]))
        else:
            agents[(label,) + key + (line["quantity"],)].append(line)
    out = csv.writer(sys.stdout, lineterminator="\n")
    out.writerow(["config", "env", "scenario", "epsilon", "quantity", "published", "agents", "agents_std",
                  "seeds", "plan_on_agents_states", "low_on_agents_states", "high_on_agents_states",
                  "agents_off_the_plan", "planner_own", "low_on_planner_states", "high_on_planner_states"])
    for (label, env, scenario, epsilon, quantity), lines in sorted(agents.items()):
        figures = {k: [float(line[k]) for line in lines] for k in ["agent", "planner", "low", "high"]}
        own = planner.get((env, scenario, epsilon, quantity))
        published = PUBLISHED.get((env, scenario), {}).get(quantity)
        row = [label, env, scenario, epsilon, quantity, published, mean(figures["agent"]),
               std(figures["agent"]), len(lines), mean(figures["planner"]), mean(figures["low"]),
               mean(figures["high"]), mean(off[(label, env, scenario, epsilon)])]
        row += [own[k] for k in ["agent", "low", "high"]] if own else [None] * 3
        out.writerow(["" if v is None else (f"{v:.4f}" if isinstance(v, float) else v) for v in row])


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("freedom", nargs="+")
    parser.add_argument("--per-agent")
    args = parser.parse_args()
    if args.per_agent:
        lines = []
        for path in args.freedom:
            with open(path, newline="") as f:
                lines += list(csv.DictReader(f))
        per_agent(lines, args.per_agent)
    else:
        if len(args.freedom) != 1:
            parser.error("the table reads one FREEDOM.csv")
        main(args.freedom[0])
