"""The shared builder: the env and modules smile-train trains with, for any robot and view."""

from __future__ import annotations

import pytest
import torch

from smile_marl.algos.build import base_env, build_modules, make_batched_env, make_training_env
from smile_marl.algos.config import derive
from smile_marl.torchrl.normalization import NormalizedEnv

pytestmark = pytest.mark.torchrl


def test_the_training_env_is_normalised_as_configured(tiny_cfg):
    s = derive(tiny_cfg())
    env = make_training_env(s)
    assert isinstance(env, NormalizedEnv)
    assert base_env(env) is env.base_env
    assert env.batch_size == torch.Size([s.num_envs])
    raw = make_training_env(derive(tiny_cfg("algo.normalize_observations=false")), num_envs=3)
    assert not isinstance(raw, NormalizedEnv) and base_env(raw) is raw
    assert raw.batch_size == torch.Size([3])


def test_the_batched_env_takes_the_settings_robot_seed_and_episode_length(tiny_cfg):
    s = derive(tiny_cfg("env=hopper", "seed=5"))
    env = make_batched_env(s, num_envs=2)
    assert env.env_id == s.env_id and env.engine.max_cycles == s.max_cycles == 100
    again = make_batched_env(s, num_envs=2, seed=5)
    assert torch.equal(env.reset()["state"], again.reset()["state"])
    other = make_batched_env(s, num_envs=2, seed=6)
    assert not torch.equal(env.reset()["state"], other.reset()["state"])


@pytest.mark.parametrize(
    ("overrides", "group", "n_agents"),
    [
        (("env=walker2d", "doi=apodt"), "joint", 6),
        (("env=hopper", "doi=none", "algo.model.critic=centralized"), "joint", 3),
        (("env=swimmer", "env.view=robot", "doi=none"), "robot", 1),
    ],
)
def test_modules_fit_the_env_they_are_built_for(tiny_cfg, overrides, group, n_agents):
    s = derive(tiny_cfg(*overrides))
    env = make_training_env(s)
    mods = build_modules(s, env)
    td = mods.policy(env.reset())
    action = td[group, "action"]
    assert action.shape == (s.num_envs, n_agents, base_env(env).agent_action_dim)
    value = mods.critic(td)[group, "state_value"]
    assert value.shape == (s.num_envs, n_agents, 1)
    env.step(td)  # the policy's action is one the env accepts
