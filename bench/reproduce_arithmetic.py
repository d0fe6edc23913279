"""The arithmetic of a `launcher reproduce`, and the time it bounds.

Reads every finished training run under a reproduce's output directory (each
`NAME/LABEL/seed-S/` with `config.toml` and `summary.json`), counts the floating-point
operations of its updates as `learner/benches/update.rs` `update_flops` counts those of
one update (the three forward passes over s and s', the weight gradients and the input
deltas, as dense products; biases, ReLUs, the loss and Adam left out), and prints per
experiment: the runs, their updates, the operations, the seconds the runs took (each
run's own `wall_seconds`, summed), and the rate those seconds give; then the whole
reproduction's operations over `--cores` cores at `--peak` GFLOP/s each: the least time
its updates can take on the machine, whatever else a run does.

    python3 bench/reproduce_arithmetic.py runs/reproduce/DATE [--cores 2] [--peak 166]

The default peak is gemm's measured rate on one core here (docs/perf/README.md,
"Against the arithmetic": 166-169 GFLOP/s on the 512 x 128 x 128 product).
"""

import argparse
import json
import sys
import tomllib
from pathlib import Path

# Observation values and actions of each env family (envs/src).
SHAPES = {"mountaincar": (2, 3), "tempreg": (9, 8)}


def linear_layers(inputs, hidden, actions, dueling):
    """(inputs, outputs) of each linear layer, as protocol's NetworkLayout::linear_layers."""
    layers = [(inputs, hidden[0])]

    def chain(out):
        width = hidden[0]
        for h in hidden[1:]:
            layers.append((width, h))
            width = h
        layers.append((width, out))

    if dueling:
        chain(1)
    chain(actions)
    return layers


def update_flops(layers, batch):
    """One update's operations, as learner/benches/update.rs counts them."""
    products = [i * o for i, o in layers]
    return 2 * batch * (5 * sum(products) - products[0])


def runs(out):
    for summary in sorted(out.glob("*/*/seed-*/summary.json")):
        run = summary.parent
        config = tomllib.loads((run / "config.toml").read_text())
        result = json.loads(summary.read_text())
        yield run.parent.parent.name, config, result


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--cores", type=int, default=2)
    parser.add_argument("--peak", type=float, default=166.0, help="GFLOP/s of one core")
    args = parser.parse_args()
    per_experiment = {}
    for experiment, config, result in runs(args.out):
        inputs, actions = SHAPES[config["env"].split("-")[0]]
        learner = config["learner"]
        layers = linear_layers(inputs, learner["hidden"], actions, learner["network"] == "dueling")
        flops = result["updates"] * update_flops(layers, learner["batch_size"])
        row = per_experiment.setdefault(experiment, [0, 0, 0.0, 0.0])
        row[0] += 1
        row[1] += result["updates"]
        row[2] += flops
        row[3] += result["wall_seconds"]
    if not per_experiment:
        sys.exit(f"no finished run under {args.out}")
    print("| experiment | runs | updates | TFLOP | run seconds | GFLOP per run second |")
    print("|---|---|---|---|---|---|")
    total = [0, 0, 0.0, 0.0]
    for experiment, row in per_experiment.items():
        total = [a + b for a, b in zip(total, row)]
        print(f"| {experiment} | {row[0]} | {row[1]:,} | {row[2] / 1e12:.1f} | {row[3]:,.0f} | {row[2] / row[3] / 1e9:.1f} |")
    print(f"| all | {total[0]} | {total[1]:,} | {total[2] / 1e12:.1f} | {total[3]:,.0f} | {total[2] / total[3] / 1e9:.1f} |")
    bound = total[2] / (args.cores * args.peak * 1e9)
    print(
        f"\nAt {args.peak:g} GFLOP/s on each of {args.cores} cores the updates alone take at least "
        f"{bound / 60:.0f} min; the runs' own seconds over {args.cores} cores are {total[3] / args.cores / 60:.0f} min."
    )


if __name__ == "__main__":
    main()
