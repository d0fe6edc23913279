"""rlshape_envs as Gymnasium users meet it; run by tests/tests/python_envs.rs."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rlshape_envs

ALL_IDS = list(rlshape_envs.IDS.values())


@pytest.mark.parametrize("gym_id", ALL_IDS)
def test_every_id_passes_gymnasiums_env_checker(gym_id):
    check_env(gym.make(gym_id).unwrapped, skip_render_check=True)


@pytest.mark.parametrize("gym_id", ALL_IDS)
def test_every_scenario_makes_and_a_bad_one_is_named(gym_id):
    env_id = {v: k for k, v in rlshape_envs.IDS.items()}[gym_id]
    for scenario in rlshape_envs.SCENARIOS[env_id]:
        env = gym.make(gym_id, scenario=scenario)
        env.reset(seed=0)
        env.step(env.action_space.sample())
    with pytest.raises(ValueError, match="unknown scenario"):
        gym.make(gym_id, scenario="no-such-scenario")


def test_mountaincar_matches_gymnasium_bit_for_bit():
    steps = 0
    for seed in range(20):
        theirs = gym.make("MountainCar-v0")
        ours = gym.make("rlshape/MountainCar-MCV1-v0")
        their_obs, _ = theirs.reset(seed=seed)
        ours.reset(seed=seed)
        ours.unwrapped.state = theirs.unwrapped.state
        actions = np.random.default_rng(seed).integers(0, 3, size=200)
        for action in actions:
            their_obs, their_reward, their_end, their_cut, _ = theirs.step(int(action))
            our_obs, our_reward, our_end, our_cut, _ = ours.step(int(action))
            steps += 1
            assert np.array_equal(np.asarray(theirs.unwrapped.state, dtype=np.float64), ours.unwrapped.state)
            assert our_obs.dtype == their_obs.dtype and np.array_equal(our_obs, their_obs)
            assert (our_reward, our_end, our_cut) == (their_reward, their_end, their_cut)
            if their_end or their_cut:
                break
    assert steps > 1000


def test_a_seed_fixes_a_trajectory():
    def trajectory(gym_id, seed):
        env = gym.make(gym_id)
        rows = [env.reset(seed=seed)[0]]
        rng = np.random.default_rng(0)
        for _ in range(300):
            obs, reward, terminated, truncated, _ = env.step(int(rng.integers(env.action_space.n)))
            rows.append(np.append(obs, reward))
            if terminated or truncated:
                rows.append(env.reset()[0])
        return rows

    for gym_id in ["rlshape/MountainCar-MCV2-v0", "rlshape/TempReg-V4.1-v0"]:
        first, again, other = trajectory(gym_id, 5), trajectory(gym_id, 5), trajectory(gym_id, 6)
        assert all(np.array_equal(a, b) for a, b in zip(first, again))
        assert not all(np.array_equal(a, b) for a, b in zip(first, other))


def test_info_and_metrics_follow_the_episodes():
    env = gym.make("rlshape/TempReg-V4.1-v0")
    env.reset(seed=3)
    finished = 0
    while finished < 2:
        _, _, terminated, truncated, info = env.step(env.action_space.sample())
        assert {"steps", "in_target_steps", "in_shown_target_steps", "switches", "heater_steps"} <= set(
            info["episode"]
        )
        if terminated or truncated:
            finished += 1
            env.reset()
    report = rlshape_envs.metrics(env)
    assert 0.0 <= report["control_score"] <= 1.0 and 0.0 <= report["heater"] <= 1.0, report
    assert rlshape_envs.metrics(env)["control_score"] is None, "metrics() forgets what it reported"

    car = gym.make("rlshape/MountainCar-MCV1-v0")
    car.reset(seed=3)
    for _ in range(400):  # the energy pump: push along the velocity
        _, _, terminated, truncated, _ = car.step(2 if car.unwrapped.state[1] >= 0 else 0)
        if terminated or truncated:
            car.reset()
    report = rlshape_envs.metrics(car)
    assert report["success_rate"] == 1.0 and sum(b["episodes"] for b in report["buckets"]) == 3, report


def test_the_vector_env_steps_the_copies_as_single_envs_with_next_step_autoreset():
    n = 4
    vector = rlshape_envs.vector_env("rlshape/MountainCar-MCV1-v0", n)
    singles = [rlshape_envs.RlshapeEnv("mountaincar-v1") for _ in range(n)]
    obs, _ = vector.reset(seed=10)
    expected = [single._native.reset(10 + k) for k, single in enumerate(singles)]
    assert np.array_equal(obs, np.array(expected, dtype=np.float32))
    rng = np.random.default_rng(1)
    ended = [False] * n
    for _ in range(450):
        actions = rng.integers(0, 3, size=n)
        obs, rewards, terminated, truncated, _ = vector.step(actions)
        for k, single in enumerate(singles):
            if ended[k]:
                row, reward, end, cut = single._native.reset_unseeded(), 0.0, False, False
            else:
                row, reward, end, cut = single._native.step(int(actions[k]))
            ended[k] = end or cut
            assert np.array_equal(obs[k], np.array(row, dtype=np.float32))
            assert (rewards[k], terminated[k], truncated[k]) == (reward, end, cut)
