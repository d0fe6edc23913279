"""The environments of the reward-shaping dissertation as Gymnasium environments.

``import rlshape_envs`` registers one id per env (the scenario is a keyword of
``gymnasium.make``)::

    import gymnasium, rlshape_envs
    env = gymnasium.make("rlshape/MountainCar-MCV2-v0", scenario="steep")
    obs, info = env.reset(seed=1)

The stepping is the project's Rust code (``rlshape_envs._native``), the same the
launcher trains on. MountainCar's unwrapped env has a settable ``state`` (position,
velocity as float64) as Gymnasium's ``MountainCarEnv`` does. ``info`` holds the
episode so far as the dissertation's metrics count it; ``metrics(env)`` gives those
metrics over the finished episodes. ``vector_env(id, n)`` steps ``n`` copies in Rust.
"""

import json

import gymnasium as gym
import numpy as np

from ._native import NativeEnv, NativeVectorEnv, env_ids

#: Gymnasium id of each env id of the launcher.
IDS = {
    "mountaincar-v1": "rlshape/MountainCar-MCV1-v0",
    "mountaincar-v2": "rlshape/MountainCar-MCV2-v0",
    "tempreg-v4.0": "rlshape/TempReg-V4.0-v0",
    "tempreg-v4.1": "rlshape/TempReg-V4.1-v0",
    "tempreg-v4.2": "rlshape/TempReg-V4.2-v0",
}
#: The scenarios of each env id.
SCENARIOS = dict(env_ids())


def _seed_of(seed):
    """The Rust env's seed (a u64) for a Gymnasium seed."""
    return int(seed) % (1 << 64)


class RlshapeEnv(gym.Env):
    """One env of the dissertation; ``env_id`` as the launcher names it."""

    metadata = {"render_modes": []}

    def __init__(self, env_id, scenario="standard"):
        self.env_id, self.scenario = env_id, scenario
        self._native = NativeEnv(env_id, scenario)
        low, high = self._native.bounds()
        self.observation_space = gym.spaces.Box(
            np.array(low, dtype=np.float32), np.array(high, dtype=np.float32), dtype=np.float32
        )
        self.action_space = gym.spaces.Discrete(self._native.action_count)

    @property
    def state(self):
        """MountainCar's (position, velocity), float64; setting it starts an episode there."""
        return np.array(self._native.state, dtype=np.float64)

    @state.setter
    def state(self, value):
        position, velocity = (float(v) for v in value)
        self._native.state = (position, velocity)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is None:
            seed = int(self.np_random.integers(0, 2**63))
        observation = self._native.reset(_seed_of(seed))
        return np.array(observation, dtype=np.float32), {"episode": self._native.episode()}

    def step(self, action):
        observation, reward, terminated, truncated = self._native.step(int(action))
        info = {"episode": self._native.episode()}
        return np.array(observation, dtype=np.float32), float(reward), terminated, truncated, info


def metrics(env):
    """The dissertation's metrics over the episodes ``env`` finished (the keys of
    ``launcher eval --json``), and forgets them."""
    native = env.unwrapped._native
    report = json.loads(native.metrics_json())
    native.clear_metrics()
    return report


class RlshapeVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` copies of one env stepped in Rust, autoreset on the next step."""

    metadata = {"autoreset_mode": gym.vector.AutoresetMode.NEXT_STEP}

    def __init__(self, env_id, num_envs, scenario="standard"):
        single = RlshapeEnv(env_id, scenario)
        self.num_envs = num_envs
        self.single_observation_space = single.observation_space
        self.single_action_space = single.action_space
        self.observation_space = gym.vector.utils.batch_space(single.observation_space, num_envs)
        self.action_space = gym.vector.utils.batch_space(single.action_space, num_envs)
        self._native = NativeVectorEnv(env_id, scenario, num_envs)
        self._width = self._native.observation_len

    def _rows(self, flat):
        return np.array(flat, dtype=np.float32).reshape(self.num_envs, self._width)

    def reset(self, *, seed=None, options=None):
        if seed is None:
            seed = int(np.random.default_rng().integers(0, 2**63))
        return self._rows(self._native.reset(_seed_of(seed))), {}

    def step(self, actions):
        flat, rewards, terminated, truncated = self._native.step([int(a) for a in actions])
        return (
            self._rows(flat),
            np.array(rewards, dtype=np.float64),
            np.array(terminated, dtype=bool),
            np.array(truncated, dtype=bool),
            {},
        )


def vector_env(gym_id, num_envs, scenario="standard"):
    """``num_envs`` copies of the env a registered id names, stepped in Rust."""
    env_id = {v: k for k, v in IDS.items()}[gym_id]
    return RlshapeVectorEnv(env_id, num_envs, scenario)


for _env_id, _gym_id in IDS.items():
    if _gym_id not in gym.registry:
        gym.register(id=_gym_id, entry_point=RlshapeEnv, kwargs={"env_id": _env_id})
