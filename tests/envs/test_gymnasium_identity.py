"""Same physics, reward, termination and infos as Gymnasium v5, to the last bit."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import smile_marl
from tests.envs.helpers import EXTRA_GYM_IDS, PAPER_IDS, random_actions, split


def _compare_episode(env_id: str, gym_id: str, seed: int, scale: float) -> int:
    env = smile_marl.make(env_id)
    ref = gym.make(gym_id)
    obs, infos = env.reset(seed=seed)
    ref_obs, ref_info = ref.reset(seed=seed)
    np.testing.assert_array_equal(env.state(), ref_obs)
    for i, a in enumerate(env.possible_agents):
        np.testing.assert_array_equal(obs[a], ref_obs[env.layout.obs_index[i]].astype(np.float32))
    for key, value in ref_info.items():  # reset infos: Gymnasium's keys, same values
        np.testing.assert_array_equal(infos["joint_0"][key], value)
    rng = np.random.default_rng(seed)
    low, high = ref.action_space.low, ref.action_space.high
    steps = 0
    while True:
        action = random_actions(rng, low, high, scale)
        ref_obs, ref_rew, ref_term, ref_trunc, ref_info = ref.step(action)
        obs, rew, term, trunc, infos = env.step(split(env, action))
        steps += 1
        np.testing.assert_array_equal(env.state(), ref_obs, err_msg=f"step {steps}")
        assert set(rew) == set(env.possible_agents)
        assert all(r == ref_rew for r in rew.values()), (steps, rew, ref_rew)
        assert all(t == ref_term for t in term.values())
        assert all(t == ref_trunc for t in trunc.values())
        for key, value in ref_info.items():
            np.testing.assert_array_equal(infos["joint_0"][key], value, err_msg=key)
        if ref_term or ref_trunc:
            assert env.agents == []
            return steps


@pytest.mark.parametrize("env_id", list(PAPER_IDS))
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_paper_robots_match_gymnasium_v5_over_full_episodes(env_id: str, seed: int) -> None:
    # Random actions at full scale (short episodes for the hoppers) and at a tenth of the range
    # (longer episodes): both are compared step by step until Gymnasium's episode ends.
    steps = _compare_episode(env_id, PAPER_IDS[env_id], seed, scale=1.0)
    steps += _compare_episode(env_id, PAPER_IDS[env_id], seed + 100, scale=0.1)
    assert steps > 2


@pytest.mark.parametrize("env_id", list(EXTRA_GYM_IDS))
def test_ant_and_humanoid_match_gymnasium_v5(env_id: str) -> None:
    for seed in (0, 1):
        _compare_episode(env_id, EXTRA_GYM_IDS[env_id], seed, scale=0.3)


def test_second_reset_without_seed_continues_the_rng_stream_like_gymnasium() -> None:
    env = smile_marl.make("smile/HalfCheetahJoints-v0")
    ref = gym.make("HalfCheetah-v5")
    env.reset(seed=5)
    ref.reset(seed=5)
    env.reset()
    ref_obs, _ = ref.reset()
    np.testing.assert_array_equal(env.state(), ref_obs)


def test_truncation_at_max_cycles_matches_gymnasium_time_limit() -> None:
    env = smile_marl.make("smile/HalfCheetahJoints-v0")
    ref = gym.make("HalfCheetah-v5", max_episode_steps=1000)
    env.reset(seed=0)
    ref.reset(seed=0)
    zero = np.zeros(6, dtype=np.float32)
    for t in range(1000):
        _, _, _, trunc, _ = env.step(split(env, zero))
        *_, ref_trunc, _ = ref.step(zero)
        assert all(v == ref_trunc for v in trunc.values()), t
    assert ref_trunc and env.agents == []


def test_many_segment_swimmer_with_three_segments_has_swimmer_v5_physics() -> None:
    env = smile_marl.make("smile/ManySegmentSwimmerJoints-v0", n_segments=3)
    ref = gym.make("Swimmer-v5")
    env.reset(seed=3)
    ref_obs, _ = ref.reset(seed=3)
    np.testing.assert_allclose(env.state(), ref_obs, rtol=0, atol=1e-12)
    rng = np.random.default_rng(0)
    for _ in range(200):
        action = rng.uniform(-1, 1, 2).astype(np.float32)
        ref_obs, ref_rew, *_ = ref.step(action)
        _, rew, *_ = env.step(split(env, action))
        np.testing.assert_allclose(env.state(), ref_obs, rtol=1e-9, atol=1e-9)
        assert rew["joint_0"] == pytest.approx(ref_rew, rel=1e-9, abs=1e-9)
