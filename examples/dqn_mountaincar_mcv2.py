"""A CleanRL-style DQN (one file, every hyper-parameter a flag) on
rlshape/MountainCar-MCV2-v0, from Python, with nothing but numpy: a 2-256-3 network with
a hand-written backward pass and Adam, a replay memory, a target network copied every
1,000 steps, ε decayed linearly, the dissertation's MountainCar final values. At the end
it plays 100 greedy episodes and prints the dissertation's metrics as JSON.

    pip install rlshape_envs-*.whl        # see the README, "Use from Python"
    python examples/dqn_mountaincar_mcv2.py --total-timesteps 150000
"""

import argparse
import json
import time

import gymnasium as gym
import numpy as np

import rlshape_envs


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env-id", default="rlshape/MountainCar-MCV2-v0")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--total-timesteps", type=int, default=150_000)
    p.add_argument("--learning-rate", type=float, default=5e-4)
    p.add_argument("--buffer-size", type=int, default=100_000)
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--target-network-frequency", type=int, default=1000)
    p.add_argument("--batch-size", type=int, default=128)
    p.add_argument("--start-e", type=float, default=1.0)
    p.add_argument("--end-e", type=float, default=0.05)
    p.add_argument("--exploration-steps", type=int, default=50_000)
    p.add_argument("--learning-starts", type=int, default=1000)
    p.add_argument("--train-frequency", type=int, default=1)
    p.add_argument("--hidden", type=int, default=256)
    p.add_argument("--eval-episodes", type=int, default=100)
    return p.parse_args()


class QNetwork:
    """inputs → hidden (ReLU) → actions, on inputs scaled to [-1, 1]."""

    def __init__(self, rng, inputs, hidden, actions, low, high):
        def layer(fan_in, fan_out):
            bound = 1.0 / np.sqrt(fan_in)  # PyTorch's nn.Linear initialisation
            return rng.uniform(-bound, bound, (fan_in, fan_out)), rng.uniform(-bound, bound, fan_out)

        self.params = [*layer(inputs, hidden), *layer(hidden, actions)]
        self.offset, self.scale = (low + high) / 2, 2 / (high - low)
        self.moments = [(np.zeros_like(p), np.zeros_like(p)) for p in self.params]
        self.steps = 0

    def forward(self, obs):
        w1, b1, w2, b2 = self.params
        x = (obs - self.offset) * self.scale
        h = np.maximum(x @ w1 + b1, 0)
        return x, h, h @ w2 + b2

    def q(self, obs):
        return self.forward(obs)[2]

    def train(self, obs, actions, targets, lr):
        """One Adam step on the mean squared TD error of the taken actions."""
        w1, b1, w2, b2 = self.params
        x, h, q = self.forward(obs)
        n = len(obs)
        rows = np.arange(n)
        td = q[rows, actions] - targets
        dq = np.zeros_like(q)
        dq[rows, actions] = 2 * td / n
        dh = (dq @ w2.T) * (h > 0)
        grads = [x.T @ dh, dh.sum(0), h.T @ dq, dq.sum(0)]
        self.steps += 1
        for k, (p, g) in enumerate(zip(self.params, grads)):
            m, v = self.moments[k]
            m[...] = 0.9 * m + 0.1 * g
            v[...] = 0.999 * v + 0.001 * g * g
            m_hat, v_hat = m / (1 - 0.9**self.steps), v / (1 - 0.999**self.steps)
            p -= lr * m_hat / (np.sqrt(v_hat) + 1e-8)
        return float(np.mean(td**2))

    def copy_from(self, other):
        self.params = [p.copy() for p in other.params]


def main():
    args = parse_args()
    rng = np.random.default_rng(args.seed)
    env = gym.make(args.env_id)
    low, high = env.observation_space.low.astype(np.float64), env.observation_space.high.astype(np.float64)
    n_obs, n_actions = env.observation_space.shape[0], env.action_space.n
    q = QNetwork(rng, n_obs, args.hidden, n_actions, low, high)
    target = QNetwork(rng, n_obs, args.hidden, n_actions, low, high)
    target.copy_from(q)
    size = args.buffer_size
    memory = {
        "obs": np.zeros((size, n_obs)), "next": np.zeros((size, n_obs)),
        "action": np.zeros(size, dtype=np.int64), "reward": np.zeros(size), "done": np.zeros(size),
    }
    obs, _ = env.reset(seed=args.seed)
    started, returns, episode_return, stored = time.time(), [], 0.0, 0
    for step in range(args.total_timesteps):
        epsilon = max(args.end_e, args.start_e - (args.start_e - args.end_e) * step / args.exploration_steps)
        action = int(rng.integers(n_actions)) if rng.random() < epsilon else int(q.q(obs[None])[0].argmax())
        next_obs, reward, terminated, truncated, _ = env.step(action)
        k = stored % size
        memory["obs"][k], memory["next"][k], memory["action"][k] = obs, next_obs, action
        memory["reward"][k], memory["done"][k] = reward, float(terminated)
        stored += 1
        episode_return += reward
        obs = next_obs
        if terminated or truncated:
            returns.append(episode_return)
            episode_return = 0.0
            obs, _ = env.reset()
            if len(returns) % 50 == 0:
                print(f"step {step + 1}: episode {len(returns)}, mean return of the last 50 "
                      f"{np.mean(returns[-50:]):.1f}, ε {epsilon:.3f}, {step / (time.time() - started):.0f} steps/s")
        if step >= args.learning_starts and step % args.train_frequency == 0:
            batch = rng.integers(0, min(stored, size), args.batch_size)
            next_value = target.q(memory["next"][batch]).max(axis=1)
            targets = memory["reward"][batch] + args.gamma * next_value * (1 - memory["done"][batch])
            q.train(memory["obs"][batch], memory["action"][batch], targets, args.learning_rate)
        if step % args.target_network_frequency == 0:
            target.copy_from(q)

    rlshape_envs.metrics(env)  # forget the training episodes
    for episode in range(args.eval_episodes):
        obs, _ = env.reset(seed=10_000 + episode)
        while True:
            obs, _, terminated, truncated, _ = env.step(int(q.q(obs[None])[0].argmax()))
            if terminated or truncated:
                break
    report = rlshape_envs.metrics(env)
    report.pop("buckets", None)
    print(json.dumps({"env": args.env_id, "steps": args.total_timesteps, "episodes": len(returns),
                      "seconds": round(time.time() - started, 1), "greedy": report}))


if __name__ == "__main__":
    main()
