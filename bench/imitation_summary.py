"""One CSV of the imitation runs' tests beside the planner they imitate.

Reads OUT_DIR/NAME/SCENARIO.json (`bench/imitation_tempreg.sh`) and the planner's
references of `final-tempreg` (docs/results/final-tempreg/references/planner/ENV/) and, as
`planner-gamma-0.9` and `planner-gamma-0.95`, those of `horizon-tempreg-final` at those
discounts (the teachers of the `-gamma-0.9` and `-gamma-0.95` networks) and, as
`planner-first-target`, that of `inside-start-tempreg-final` from the first target (the
teacher of the `-first-target` networks), and writes
OUT_DIR/summary.csv: per network (and per planner env) and scenario, the return under the
env's own reward and the test figures, and on V4.1 the return's parts: the +20s (20 per
switch met within 1°, `preheat_score_1deg` of the episode's 12 switches), the energy term
(288 steps of 0.5 · (window − heater − cooler)) and the band penalties (the rest), as
`bench/tempreg_return_parts.py` splits a return step by step.

    python3 bench/imitation_summary.py [OUT_DIR]
"""

import csv
import glob
import json
import os
import sys

STEPS = 288
SWITCHES = 12
BONUS = 20.0
FIGURES = ["control_score", "preheat_score", "preheat_score_1deg", "heater", "cooler", "window",
           "energy_per_step"]
PLANNERS = [("planner", "docs/results/final-tempreg/references/planner"),
            ("planner-gamma-0.9", "docs/results/horizon-tempreg-final/references/planner-gamma-0.9"),
            ("planner-gamma-0.95", "docs/results/horizon-tempreg-final/references/planner-gamma-0.95"),
            ("planner-first-target",
             "docs/results/inside-start-tempreg-final/references/planner-first-target")]


def row(name, result):
    out = {"network": name, "env": result["env"], "scenario": result["scenario"],
           "episodes": result["episodes"], "return": result["mean_training_reward"]}
    out.update({key: result[key] for key in FIGURES})
    if result["env"] == "tempreg-v4.1" and result["scenario"] == "standard":
        bonus = BONUS * SWITCHES * result["preheat_score_1deg"]
        energy = STEPS * 0.5 * (result["window"] - result["heater"] - result["cooler"])
        out.update({"bonus_part": bonus, "energy_part": energy,
                    "band_part": result["mean_training_reward"] - bonus - energy})
    return out


def main():
    out_dir = sys.argv[1] if len(sys.argv) > 1 else "docs/results/imitation-tempreg"
    rows = []
    for path in sorted(glob.glob(os.path.join(out_dir, "*", "*.json"))):
        with open(path) as f:
            rows.append(row(os.path.basename(os.path.dirname(path)), json.load(f)))
    envs = sorted({r["env"] for r in rows})
    for name, planner in PLANNERS:
        for env in envs:
            for path in sorted(glob.glob(os.path.join(planner, env, "*.json"))):
                with open(path) as f:
                    rows.append(row(name, json.load(f)))
    columns = ["network", "env", "scenario", "episodes", "return"] + FIGURES + [
        "bonus_part", "energy_part", "band_part"]
    with open(os.path.join(out_dir, "summary.csv"), "w", newline="") as f:
        writer = csv.DictWriter(f, columns, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)


if __name__ == "__main__":
    main()
