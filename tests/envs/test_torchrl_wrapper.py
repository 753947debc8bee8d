"""TorchRL's own PettingZooWrapper on our envs (needs the torchrl extra)."""

from __future__ import annotations

import warnings

import pytest

import smile_marl

pytest.importorskip("torchrl")
from torchrl.envs import PettingZooWrapper
from torchrl.envs.utils import check_env_specs

pytestmark = pytest.mark.torchrl


@pytest.mark.parametrize("env_id", smile_marl.registered_ids())
def test_pettingzoo_wrapper_groups_joints_and_passes_check_env_specs(env_id: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # TorchRL warns about the PettingZoo version it tested
        env = PettingZooWrapper(env=smile_marl.make(env_id), return_state=True, seed=0)
    assert list(env.group_map) == ["joint"]
    check_env_specs(env)
    td = env.rollout(8)
    n = len(env.group_map["joint"])
    assert td["joint", "observation"].shape[:2] == (8, n)
    assert td["next", "joint", "reward"].shape == (8, n, 1)
    assert td["state"].shape[-1] == smile_marl.make(env_id).state_space.shape[0]


def test_a_float32_state_for_centralised_critics() -> None:
    """``state_dtype="float32"``: TorchRL's wrapper gives a float32 ``state`` that a float32
    critic takes as it is (no DoubleToFloat), equal to the float64 state cast."""
    import numpy as np
    import torch

    env32 = smile_marl.make("smile/HopperJoints-v0", state_dtype="float32")
    env64 = smile_marl.make("smile/HopperJoints-v0")
    env32.reset(seed=3)
    env64.reset(seed=3)
    assert env32.state_space.dtype == np.float32 and env32.state().dtype == np.float32
    assert np.array_equal(env32.state(), env64.state().astype(np.float32))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = PettingZooWrapper(env=env32, return_state=True, seed=0)
    check_env_specs(env)
    td = env.rollout(4)
    assert td["state"].dtype == torch.float32
    critic = torch.nn.Linear(td["state"].shape[-1], 1)
    assert critic(td["state"]).shape == (4, 1)
