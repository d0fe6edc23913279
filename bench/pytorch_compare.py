"""The learner's update and the actor's greedy action in PyTorch, beside this project's.

Measures, on one thread, the same stages as `cargo bench -p learner --bench update` and
`cargo bench -p actor --bench greedy`: a DDQN update (sample a batch from a replay of
20,000 random transitions, online forward over s, online and target forwards over s',
gather, MSE, backward, Adam at 5e-4, the target copied every 1000 updates) for 2-256-3 at batch 512 and 9-128-128-8 at batch
256, and greedy actions for one observation and for 64 (one batched forward in both, as
each actor makes it). Then it
reads criterion's estimates from the project's `target/criterion` (run those two benches
first) and prints both with their ratio.

    pip install torch numpy
    cargo bench -p learner --bench update && cargo bench -p actor --bench greedy
    python3 bench/pytorch_compare.py [--criterion target/criterion] [--json out.json]

The script installs nothing itself.
"""

import argparse
import copy
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

REPLAY = 20_000
GAMMA = 0.99
LEARNING_RATE = 5e-4
TARGET_UPDATE = 1000


def network(inputs, hidden, actions):
    layers, width = [], inputs
    for size in hidden:
        layers += [nn.Linear(width, size), nn.ReLU()]
        width = size
    return nn.Sequential(*layers, nn.Linear(width, actions))


def median_seconds(step, repeats, per_repeat):
    """The median over `repeats` timings of `per_repeat` calls, per call."""
    for _ in range(per_repeat):
        step()
    timings = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(per_repeat):
            step()
        timings.append((time.perf_counter() - start) / per_repeat)
    return statistics.median(timings)


def ddqn_update(inputs, hidden, actions, batch_size, rng):
    online = network(inputs, hidden, actions)
    target = copy.deepcopy(online)
    optimizer = torch.optim.Adam(online.parameters(), lr=LEARNING_RATE)
    obs = torch.from_numpy(rng.uniform(-1, 1, (REPLAY, inputs)).astype(np.float32))
    next_obs = torch.from_numpy(rng.uniform(-1, 1, (REPLAY, inputs)).astype(np.float32))
    action = torch.from_numpy(rng.integers(0, actions, REPLAY))
    reward = torch.full((REPLAY,), -1.0)
    not_done = torch.from_numpy((rng.random(REPLAY) >= 0.01).astype(np.float32))

    updates = 0

    def step():
        nonlocal updates
        index = torch.randint(0, REPLAY, (batch_size,))
        with torch.no_grad():
            s_next = next_obs[index]
            best = online(s_next).argmax(dim=1, keepdim=True)
            next_value = target(s_next).gather(1, best).squeeze(1)
            y = reward[index] + GAMMA * not_done[index] * next_value
        q = online(obs[index]).gather(1, action[index].unsqueeze(1)).squeeze(1)
        loss = nn.functional.mse_loss(q, y)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        updates += 1
        if updates % TARGET_UPDATE == 0:
            target.load_state_dict(online.state_dict())

    return step


def greedy(inputs, hidden, actions, batch):
    """One forward over `batch` observations and their argmax, as PyTorch is best used
    (this project's actor instead acts on its envs' observations one after another)."""
    q = network(inputs, hidden, actions)
    observations = torch.linspace(-0.3, 0.3, inputs) + 0.01 * torch.arange(batch).unsqueeze(1)

    def step():
        with torch.no_grad():
            q(observations).argmax(dim=1).tolist()

    return step


# (stage, criterion's directory under target/criterion, make the PyTorch step, calls per timing)
STAGES = [
    ("DDQN update 2-256-3, batch 512", "ddqn_update/Fused_2-256-3_batch-512",
     lambda rng: ddqn_update(2, [256], 3, 512, rng), 50),
    ("DDQN update 9-128-128-8, batch 256", "ddqn_update/Fused_9-128-128-8_batch-256",
     lambda rng: ddqn_update(9, [128, 128], 8, 256, rng), 50),
    ("greedy action 2-256-3, batch 1", "greedy_action/2-256-3_batch-1",
     lambda rng: greedy(2, [256], 3, 1), 2000),
    ("greedy action 2-256-3, batch 64", "greedy_action/2-256-3_batch-64",
     lambda rng: greedy(2, [256], 3, 64), 50),
    ("greedy action 9-128-128-8, batch 1", "greedy_action/9-128-128-8_batch-1",
     lambda rng: greedy(9, [128, 128], 8, 1), 2000),
    ("greedy action 9-128-128-8, batch 64", "greedy_action/9-128-128-8_batch-64",
     lambda rng: greedy(9, [128, 128], 8, 64), 200),
]


def criterion_seconds(root, name):
    """Criterion's estimate as its report prints it: the slope of its linear sampling,
    else the mean."""
    estimates = root / name / "new" / "estimates.json"
    if not estimates.is_file():
        return None
    estimates = json.loads(estimates.read_text())
    return (estimates.get("slope") or estimates["mean"])["point_estimate"] * 1e-9


def microseconds(seconds):
    return "–" if seconds is None else f"{seconds * 1e6:,.2f} µs"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--criterion", type=Path, default=Path("target/criterion"),
                        help="criterion's output directory (default: target/criterion)")
    parser.add_argument("--repeats", type=int, default=7, help="timings per stage (default 7)")
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args()

    torch.set_num_threads(1)
    torch.manual_seed(1)
    rng = np.random.default_rng(1)
    rows = []
    for stage, criterion_name, make_step, per_repeat in STAGES:
        pytorch = median_seconds(make_step(rng), args.repeats, per_repeat)
        ours = criterion_seconds(args.criterion, criterion_name)
        rows.append({"stage": stage, "pytorch_seconds": pytorch, "ours_seconds": ours,
                     "speedup": None if ours is None else pytorch / ours})
        print(f"measured {stage}", file=sys.stderr)

    print(f"PyTorch {torch.__version__}, 1 thread; ours: criterion's estimates from {args.criterion}")
    print("| stage | PyTorch | ours | PyTorch / ours |\n|---|---|---|---|")
    for row in rows:
        ratio = "–" if row["speedup"] is None else f"{row['speedup']:.1f}×"
        print(f"| {row['stage']} | {microseconds(row['pytorch_seconds'])} | "
              f"{microseconds(row['ours_seconds'])} | {ratio} |")
    missing = [row["stage"] for row in rows if row["ours_seconds"] is None]
    if missing:
        print(f"no criterion result for: {', '.join(missing)} (run the cargo benches first)",
              file=sys.stderr)
    if args.json:
        args.json.write_text(json.dumps({"torch": torch.__version__, "stages": rows}, indent=2))


if __name__ == "__main__":
    main()
