"""Pins every TorchRL / tensordict internal listed in smile_marl.torchrl.internals: each test
fails when a release renames or removes what smile_marl relies on."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.collectors import Collector
from torchrl.envs import EnvBase
from torchrl.envs.transforms import Transform

import smile_marl
from smile_marl.torchrl.internals import collector_carrier


def test_the_collector_carries_the_step_in_flight() -> None:
    env = smile_marl.make_torchrl_env("smile/HopperJoints-v0", num_envs=2, seed=0, nthread=1)
    collector = Collector(env, None, frames_per_batch=8, total_frames=-1)
    try:
        batch = next(iter(collector))
        carrier = collector_carrier(collector)
        assert isinstance(carrier, TensorDict) and carrier.batch_size == torch.Size([2])
        # what the next frame is collected from: the last frame's next observation (or a reset)
        last = batch[:, -1]["next", "joint", "observation"]
        done = batch[:, -1]["next", "done"][:, 0]
        kept = ~done
        assert torch.equal(carrier["joint", "observation"][kept], last[kept])
    finally:
        collector.shutdown()
    with pytest.raises(RuntimeError, match="keeps no '_carrier'"):
        collector_carrier(object())


def test_tensordict_internals_of_the_fused_step() -> None:
    td = TensorDict({"a": torch.zeros(3, 2)}, batch_size=[3])
    assert isinstance(td._tensordict, dict) and set(td._tensordict) == {"a"}
    assert td._device is None and td._batch_size == torch.Size([3])
    assert td._get_str("a", None) is td.get("a") and td._get_str("b", None) is None
    td._set_str("b", torch.ones(3), validated=True, inplace=False, non_blocking=False)
    assert torch.equal(td["b"], torch.ones(3))
    made = TensorDict._new_unsafe({"c": torch.ones(3)}, batch_size=torch.Size([3]), device=None,
                                  nested=False)  # fmt: skip
    assert made.batch_size == torch.Size([3]) and torch.equal(made["c"], torch.ones(3))


def test_torchrl_env_and_transform_hooks() -> None:
    env = smile_marl.make_torchrl_env("smile/HopperJoints-v0", num_envs=1, seed=0, nthread=1)
    assert isinstance(env, EnvBase) and env._post_step_mdp_hooks is None
    assert callable(Transform._step)
