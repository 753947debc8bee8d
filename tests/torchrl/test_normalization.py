"""RunningNorm and NormalizedEnv: the fused path equals TorchRL's generic TransformedEnv path."""

from __future__ import annotations

import pytest
import torch
from torchrl.envs import Compose, EnvBase, RewardSum, Transform, TransformedEnv

import smile_marl
from smile_marl.torchrl.normalization import NormalizedEnv, RunningNorm
from tests.torchrl.helpers import assert_steps_match

pytestmark = pytest.mark.torchrl


def _norm(base) -> RunningNorm:
    shapes = [(base.n_group_agents, base.agent_obs_dim), (base.layout.state_dim,)]
    return RunningNorm([(base.group, "observation"), "state"], shapes)


def _pair(env_id: str, view: str = "joints"):
    bases = [
        smile_marl.make_torchrl_env(env_id, num_envs=3, seed=4, max_cycles=7, view=view)
        for _ in range(2)
    ]
    return NormalizedEnv(bases[0], _norm(bases[0])), TransformedEnv(bases[1], _norm(bases[1]))


@pytest.mark.parametrize(
    ("env_id", "view"),
    [("smile/HopperJoints-v0", "joints"), ("smile/HalfCheetahJoints-v0", "robot")],
)
def test_fused_normalised_step_equals_transformed_envs_generic_path(env_id, view) -> None:
    fast, ref = _pair(env_id, view)
    G = fast.base_env.group
    generic = EnvBase._step_and_maybe_reset  # TransformedEnv's generic path
    ended = assert_steps_match(fast, ref, group=G, generic_step=generic, gate="_fused_ok")
    assert ended >= 3 * 5  # resets (normalised by the transform's _reset) were compared
    for name, buf in ref.transform.state_dict().items():  # the same statistics afterwards
        torch.testing.assert_close(fast.transform.state_dict()[name], buf, rtol=0, atol=0)
    _, td = fast.step_and_maybe_reset(fast.reset().update(fast.full_action_spec.zero()))
    normalised = td[G, "observation"]
    assert normalised.abs().max() <= 10.0 and normalised.abs().mean() < 3.0


def test_other_transforms_take_the_generic_path() -> None:
    base = smile_marl.make_torchrl_env("smile/HopperJoints-v0", num_envs=2, seed=0)
    env = NormalizedEnv(
        base, Compose(_norm(base), RewardSum(in_keys=[("joint", "reward")], reset_keys=["_reset"]))
    )
    td = env.reset()
    assert not env._fused_ok(td)
    td.set(("joint", "action"), torch.zeros(2, 3, 1))
    _, td = env.step_and_maybe_reset(td)  # TransformedEnv's generic path, still correct
    assert td["joint", "episode_reward"].shape == (2, 3, 1)
    plain = NormalizedEnv(base, Compose(_norm(base)))
    assert plain._fused_ok(plain.reset())
    base.run_type_checks = True  # (TransformedEnv reads its base env's)
    assert not plain._fused_ok(plain.reset())
    # The fused path skips post-step-mdp hooks: RunningNorm must not grow one unnoticed.
    assert RunningNorm._post_step_mdp_hooks is Transform._post_step_mdp_hooks


def test_bad_action_through_the_fused_path_is_a_clear_error() -> None:
    base = smile_marl.make_torchrl_env("smile/HopperJoints-v0", num_envs=2, seed=0)
    env = NormalizedEnv(base, _norm(base))
    td = env.reset()
    before = base.engine.state()
    with pytest.raises(ValueError, match="must have shape"):
        env.step_and_maybe_reset(td.set(("joint", "action"), torch.zeros(2, 3, 2)))
    torch.testing.assert_close(torch.as_tensor(base.engine.state()), torch.as_tensor(before))
