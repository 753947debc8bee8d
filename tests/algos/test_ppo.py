"""The PPO wiring: eq. 5's gradient mixing on a real policy, keys, shared modules."""

from __future__ import annotations

import pytest
import torch

import smile_marl
from smile_marl.algos.build import build_modules
from smile_marl.algos.config import derive

pytestmark = pytest.mark.torchrl


def _setup(tiny_cfg, *overrides):
    s = derive(tiny_cfg(*overrides))
    env = smile_marl.make_torchrl_env(s.env_id, num_envs=4, seed=0)
    mods = build_modules(s, env)
    with torch.no_grad():
        batch = env.rollout(16, mods.policy, break_when_any_done=False)
    mods.loss.value_estimator(
        batch,
        params=mods.loss.critic_network_params,
        target_params=mods.loss.target_critic_network_params,
    )
    return s, mods, batch.reshape(-1)


def _total(mods, data):
    out = mods.loss(data)
    return out["loss_objective"] + out["loss_critic"] + out["loss_entropy"]


@pytest.mark.parametrize("target", ["transition", "running"])
@pytest.mark.parametrize("support", ["dense", "podt"])
def test_gradient_mixing_on_the_real_policy(tiny_cfg, support: str, target: str) -> None:
    _, mods, data = _setup(
        tiny_cfg,
        "doi=apodt",
        f"doi.kwargs.support={support}",
        "doi.kwargs.tau=0.3",
        f"doi.kwargs.target={target}",
    )
    coord = mods.coordination
    theta = coord.attention_parameters()
    others = [p for p in mods.loss.parameters() if all(p is not t for t in theta)]
    # The PPO loss's gradient (separately computed) and the alignment gradient.
    g_pol = torch.autograd.grad(_total(mods, data), theta + others, allow_unused=True)
    _, w_a = coord.coordinate(data["joint", "observation"])
    w_p = coord.alignment_target(data)
    g_ap = torch.autograd.grad(coord.alignment_loss(w_a, w_p), theta, allow_unused=True)
    z = [torch.zeros_like(p) for p in theta + others]
    g_pol = [z[i] if g is None else g for i, g in enumerate(g_pol)]
    g_ap = [z[i] if g is None else g for i, g in enumerate(g_ap)]
    assert any(g.abs().sum() > 0 for g in g_pol[: len(theta)]), "PPO must reach the attention"
    assert any(g.abs().sum() > 0 for g in g_ap), "the alignment must reach the attention"

    def check() -> None:
        for p, gp, ga in zip(theta, g_pol, g_ap):
            torch.testing.assert_close(p.grad, 0.7 * gp + 0.3 * ga, rtol=1e-4, atol=1e-6)
        for p, gp in zip(others, g_pol[len(theta) :]):
            if p.grad is not None:
                torch.testing.assert_close(p.grad, gp, rtol=1e-4, atol=1e-6)

    # Two passes: backward of the PPO loss, then eq. 5 with mix_gradients.
    for p in theta + others:
        p.grad = None
    _total(mods, data).backward()
    coord.mix_gradients(data)
    check()
    # One pass, as the trainer does it: the loss's own attention, one backward.
    for p in theta + others:
        p.grad = None
    with coord.capture_attention() as cap:
        total = _total(mods, data)
    assert len(cap) == 1 and cap[0].requires_grad
    align = coord.single_pass_alignment(cap[0], data)
    (total + coord.single_pass_coefficient * align).backward()
    coord.finish_single_pass()
    check()


def test_the_loss_uses_the_joint_keys(tiny_cfg) -> None:
    _, mods, data = _setup(tiny_cfg, "doi=none")
    keys = mods.loss.tensor_keys
    assert keys.reward == ("joint", "reward") and keys.action == ("joint", "action")
    assert keys.value == ("joint", "state_value") and keys.advantage == ("joint", "advantage")
    assert data["joint", "advantage"].shape == data["joint", "state_value"].shape
    assert data["joint", "state_value"].shape[-2:] == (6, 1)


def test_actor_and_critic_share_one_coordination_module(tiny_cfg) -> None:
    _, mods, _ = _setup(tiny_cfg, "doi=attention")
    actor_mods = set(map(id, mods.policy.modules()))
    critic_mods = set(map(id, mods.critic.modules()))
    assert id(mods.coordination) in actor_mods & critic_mods


def test_a_centralised_critic_reads_the_state_not_the_coordination_module(tiny_cfg) -> None:
    _, mods, data = _setup(tiny_cfg, "doi=apodt", "algo.model.critic=centralized")
    assert id(mods.coordination) not in set(map(id, mods.critic.modules()))
    assert mods.critic.in_keys == ["state"]
    values = mods.critic(data.exclude(("joint", "state_value")))["joint", "state_value"]
    assert (values == values[..., :1, :]).all()  # one value of the robot, given to every joint


@pytest.mark.parametrize("doi", ["apodt", "attention", "podt", "none"])
def test_shared_forward_saves_a_pass_and_changes_no_gradient(tiny_cfg, doi: str, monkeypatch):
    # the decentralised critic reads ŝ_i too: two passes through the module, or one shared
    _, mods, data = _setup(tiny_cfg, f"doi={doi}", "algo.model.critic=decentralized")
    coord, params = mods.coordination, list(mods.loss.parameters())
    calls = {"n": 0}
    real = coord.coordinate

    def counting(obs):
        calls["n"] += 1
        return real(obs)

    monkeypatch.setattr(coord, "coordinate", counting)

    def grads(shared: bool):
        for p in params:
            p.grad = None
        calls["n"] = 0
        with coord.shared_forward() if shared else torch.enable_grad():
            _total(mods, data).backward()
        return [p.grad for p in params], calls["n"]

    plain, n_plain = grads(False)
    shared, n_shared = grads(True)
    assert n_plain == 2 and n_shared == 1  # the actor's and the critic's pass, then one
    for a, b in zip(plain, shared):
        assert (a is None) == (b is None)
        if a is not None:
            torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-8)
    # outside the block nothing is cached
    calls["n"] = 0
    _total(mods, data)
    assert calls["n"] == 2
