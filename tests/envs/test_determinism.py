"""Multi-step determinism under a seed, reset observations included (PettingZoo's seed test
stops after one step and never compares reset observations)."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import smile_marl

IDS = smile_marl.registered_ids()


def _trajectory(env_id: str, seed: int, steps: int = 60, **kwargs) -> list[np.ndarray]:
    env = smile_marl.make(env_id, **kwargs)
    out = []
    obs, _ = env.reset(seed=seed)
    out.append(np.stack([obs[a] for a in env.possible_agents]))
    for agent in env.possible_agents:
        env.action_space(agent).seed(seed)
    for _ in range(steps):
        if not env.agents:
            obs, _ = env.reset()
        else:
            obs, rew, *_ = env.step({a: env.action_space(a).sample() for a in env.agents})
            out.append(np.array([rew[a] for a in env.possible_agents]))
        out.append(np.stack([obs[a] for a in env.possible_agents]))
    return out


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_trajectory_across_resets(env_id: str) -> None:
    a = _trajectory(env_id, seed=7)
    b = _trajectory(env_id, seed=7)
    assert len(a) == len(b)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("env_id", IDS)
def test_different_seeds_give_different_initial_states(env_id: str) -> None:
    a, b = _trajectory(env_id, seed=1, steps=0), _trajectory(env_id, seed=2, steps=0)
    assert not np.array_equal(a[0], b[0])


@pytest.mark.parametrize("env_id", IDS)
def test_pickle_round_trip_recreates_the_same_env(env_id: str) -> None:
    env = smile_marl.make(env_id, max_cycles=77)
    clone = pickle.loads(pickle.dumps(env))
    assert type(clone) is type(env) and clone.max_cycles == 77
    assert clone.possible_agents == env.possible_agents
    o1, _ = env.reset(seed=3)
    o2, _ = clone.reset(seed=3)
    for agent in env.possible_agents:
        np.testing.assert_array_equal(o1[agent], o2[agent])


def test_pickle_keeps_robot_arguments() -> None:
    env = smile_marl.make("smile/ManySegmentSwimmerJoints-v0", n_segments=6, ctrl_cost_weight=0.5)
    clone = pickle.loads(pickle.dumps(env))
    assert len(clone.possible_agents) == 5
    assert clone.robot.params["ctrl_cost_weight"] == 0.5
