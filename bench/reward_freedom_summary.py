"""One table of `runtime/examples/reward_freedom.rs`'s lines: per env, scenario, ε and
quantity, the published figure (SPEC.md, section 4.5's results), the agents' mean and
standard deviation over their seeds (each run directory `.../LABEL/seed-N` one agent of
the configuration LABEL), the planner's choice on the agents' own states and the range
the reward leaves there (means over the agents), the same for the planner's own
episodes, and the agents' share of steps off the plan.

    python3 bench/reward_freedom_summary.py FREEDOM.csv > SUMMARY.csv
"""

import csv
import statistics
import sys
from collections import defaultdict

# SPEC.md, "Dissertation's results": heater / cooler / window shares and energy per step.
PUBLISHED = {
    ("tempreg-v4.0", "standard"): {"heater": 0.33, "cooler": 0.33, "window": 0.48, "energy": 0.33},
    ("tempreg-v4.1", "standard"): {"heater": 0.34, "cooler": 0.34, "window": 0.65, "energy": 0.34},
    ("tempreg-v4.0", "switch-12"): {"energy": 0.41},
    ("tempreg-v4.1", "switch-12"): {"energy": 0.37},
    ("tempreg-v4.0", "switch-144"): {"energy": 0.57},
    ("tempreg-v4.1", "switch-144"): {"energy": 0.56},
    ("tempreg-v4.0", "hot"): {"heater": 0.30, "cooler": 0.26, "window": 0.60},
    ("tempreg-v4.1", "hot"): {"heater": 0.29, "cooler": 0.37, "window": 0.76},
    ("tempreg-v4.0", "small-changes"): {"energy": 0.27},
    ("tempreg-v4.1", "small-changes"): {"energy": 0.26},
    ("tempreg-v4.0", "fast-small"): {"heater": 0.20, "cooler": 0.29, "window": 0.41, "energy": 0.25},
    ("tempreg-v4.1", "fast-small"): {"heater": 0.22, "cooler": 0.18, "window": 0.42, "energy": 0.21},
}


def mean(values):
    return statistics.fmean(values) if values else None


def std(values):
    return statistics.stdev(values) if len(values) > 1 else None


def main(path):
    agents = defaultdict(list)
    planner = {}
    off = defaultdict(list)
    with open(path, newline="") as f:
        for line in csv.DictReader(f):
            key = (line["env"], line["scenario"], line["epsilon"])
            if line["actor"].startswith("planner:"):
                if line["quantity"] != "off_the_plan":
                    planner[key + (line["quantity"],)] = line
                continue
            label = line["actor"].rstrip("/").split("/")[-2]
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
    main(sys.argv[1])
