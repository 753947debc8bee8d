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
