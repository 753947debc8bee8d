"""Reward terms in infos sum to the reward; info keys are the same at reset and every step."""

from __future__ import annotations

import numpy as np
import pytest

import smile_marl

IDS = smile_marl.registered_ids()


@pytest.mark.parametrize("env_id", IDS)
def test_reward_terms_sum_to_the_team_reward_and_keys_never_change(env_id: str) -> None:
    env = smile_marl.make(env_id)
    _, infos = env.reset(seed=0)
    keys = set(infos["joint_0"])
    assert "unstable" in keys and "reward_ctrl" in keys and "reward_forward" in keys
    for agent in env.possible_agents:
        env.action_space(agent).seed(0)
    for _ in range(50):
        if not env.agents:
            _, infos = env.reset()
            assert set(infos["joint_0"]) == keys
            continue
        _, rew, _, _, infos = env.step({a: env.action_space(a).sample() for a in env.agents})
        info = infos["joint_0"]
        assert set(info) == keys
        terms = [v for k, v in info.items() if k.startswith("reward_")]
        assert sum(terms) == pytest.approx(rew["joint_0"], rel=1e-12, abs=1e-12)
        assert len(set(rew.values())) == 1  # the team reward goes to every agent
        assert all(isinstance(r, float) for r in rew.values())


def test_per_agent_ctrl_cost_splits_the_control_cost() -> None:
    team = smile_marl.make("smile/HalfCheetahJoints-v0")
    own = smile_marl.make("smile/HalfCheetahJoints-v0", per_agent_ctrl_cost=True)
    team.reset(seed=0)
    _, infos = own.reset(seed=0)
    assert "reward_ctrl_agent" in infos["joint_0"]
    action = {a: np.array([0.1 * (i + 1)], np.float32) for i, a in enumerate(own.possible_agents)}
    _, r_team, *_ = team.step(action)
    _, r_own, _, _, infos = own.step(action)
    ctrl = infos["joint_0"]["reward_ctrl"]
    per_agent = [infos[a]["reward_ctrl_agent"] for a in own.possible_agents]
    assert sum(per_agent) == pytest.approx(ctrl, rel=1e-6)
    for i, a in enumerate(own.possible_agents):
        assert per_agent[i] == pytest.approx(-0.1 * (0.1 * (i + 1)) ** 2, rel=1e-5)
        assert r_own[a] == pytest.approx(r_team[a] - ctrl + per_agent[i], rel=1e-9)
    assert len(set(r_own.values())) == 6


@pytest.mark.parametrize("env_id", IDS)
def test_infos_and_observations_are_snapshots_not_views_of_the_simulation(env_id: str) -> None:
    env = smile_marl.make(env_id)
    env.reset(seed=0)
    obs1, _, _, _, infos1 = env.step({a: env.action_space(a).sample() for a in env.agents})
    saved = {k: np.copy(v) for k, v in infos1["joint_0"].items()}
    saved_obs = np.copy(obs1["joint_0"])
    for _ in range(3):
        if env.agents:
            env.step({a: env.action_space(a).sample() for a in env.agents})
    for k, v in saved.items():
        np.testing.assert_array_equal(infos1["joint_0"][k], v, err_msg=k)
    np.testing.assert_array_equal(obs1["joint_0"], saved_obs)
    assert np.isscalar(infos1["joint_0"]["x_position"])
