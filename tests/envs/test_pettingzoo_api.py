"""PettingZoo's own API, seed, max-cycles and render tests on every registered env."""

from __future__ import annotations

import functools
import importlib

import pettingzoo
import pytest
from pettingzoo.test import (
    api_test,
    max_cycles_test,
    parallel_api_test,
    parallel_seed_test,
    render_test,
)

import smile_marl
from smile_marl.envs.registry import ENV_MODULES

IDS = smile_marl.registered_ids()


@pytest.mark.parametrize("env_id", IDS)
def test_parallel_api(env_id: str) -> None:
    parallel_api_test(smile_marl.make(env_id), num_cycles=300)


@pytest.mark.parametrize("env_id", IDS)
def test_aec_api(env_id: str) -> None:
    api_test(pettingzoo.make("aec", env_id, max_cycles=50), num_cycles=50)


@pytest.mark.parametrize("env_id", IDS)
def test_parallel_seed(env_id: str) -> None:
    parallel_seed_test(functools.partial(smile_marl.make, env_id), num_cycles=50)


@pytest.mark.parametrize("module", sorted(ENV_MODULES.values()))
def test_max_cycles(module: str) -> None:
    max_cycles_test(importlib.import_module(f"smile_marl.envs.{module}"))


@pytest.mark.render
@pytest.mark.parametrize("env_id", ["smile/HalfCheetahJoints-v0", "smile/HopperJoints-v0"])
def test_render(env_id: str) -> None:
    def env_fn(render_mode=None):
        return pettingzoo.make("aec", env_id, render_mode=render_mode, width=64, height=48)

    render_test(env_fn)


@pytest.mark.render
def test_rgb_array_renders_the_robot_headless() -> None:
    env = smile_marl.make(
        "smile/HalfCheetahJoints-v0", render_mode="rgb_array", width=96, height=64
    )
    env.reset(seed=0)
    image = env.render()
    env.close()
    assert image.shape == (64, 96, 3) and image.dtype.name == "uint8"
    assert image.std() > 5, "the image is blank"


def test_render_without_mode_warns_and_returns_none() -> None:
    env = smile_marl.make("smile/HalfCheetahJoints-v0")
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None
