"""The Gymnasium environment: the checker passes without warnings, vector envs work, seeded
resets repeat, a zero action is the run without control."""

import struct
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import pcsim
import pcsim.gym
from pcsim.gym import PantographEnv

LINE = {"catenary.spans": 12, "train.start_m": 17, "stats.skip_start_spans": 4, "stats.skip_end_spans": 2}


def test_check_env_passes_without_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make("pcsim/Pantograph-v0", overrides=LINE).unwrapped)


def test_make_vec_sync():
    v = gym.make_vec("pcsim/Pantograph-v0", num_envs=2, vectorization_mode="sync", overrides=LINE)
    obs, _ = v.reset(seed=7)
    assert obs.shape == (2, 5) and v.observation_space.contains(obs)
    for _ in range(20):
        obs, rew, term, trunc, _ = v.step(v.action_space.sample())
        assert rew.shape == (2,) and np.all(np.isfinite(rew))
    v.close()


def episode(env, policy, seed):
    obs, _ = env.reset(seed=seed)
    total = 0.0
    while True:
        obs, r, term, trunc, info = env.step(policy(obs))
        total += r
        assert env.observation_space.contains(obs)
        if term or trunc:
            return total, info


def test_zero_action_is_the_run_without_control():
    env = PantographEnv(overrides=LINE, randomize=False)
    _, info = episode(env, lambda o: np.zeros(1, np.float32), 0)
    want = pcsim.run(overrides=LINE, trace=False)
    assert struct.pack("<d", info["summary"]["std_n"]) == struct.pack("<d", want.std_n)


def test_seeded_resets_repeat_and_differ():
    ov = {**LINE, "control.sensor_noise_n": 2.0}
    env = PantographEnv(overrides=ov)
    rng = np.random.default_rng(0)
    acts = [rng.uniform(-1, 1, 1).astype(np.float32) for _ in range(100)]

    def rollout(seed):
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for a in acts:
            out.append(env.step(a)[0])
        return np.array(out)

    assert np.array_equal(rollout(3), rollout(3))
    assert not np.array_equal(rollout(3), rollout(4))


def test_bad_arguments():
    with pytest.raises(ValueError, match="torque_penalty"):
        PantographEnv(torque_penalty=-1)
    with pytest.raises(pcsim.ScenarioError):
        PantographEnv(overrides={"catenary.spans": 0})
