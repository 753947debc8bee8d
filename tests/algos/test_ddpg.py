"""DDPGLearner: one update is the DDPG rule, written out by hand here."""

from __future__ import annotations

import copy

import pytest

torch = pytest.importorskip("torch")
from tensordict import TensorDict  # noqa: E402

from smile_marl.algos.ddpg import DDPGLearner, DDPGSettings  # noqa: E402

S, A, B, GAMMA, TAU = 5, 3, 16, 0.9, 0.05


def _settings() -> DDPGSettings:
    return DDPGSettings(
        num_envs=1,
        buffer_size=100,
        batch_size=B,
        learning_starts=0,
        actor_lr=1e-2,
        critic_lr=2e-2,
        polyak_tau=TAU,
        exploration_noise=0.1,
        hidden=(8, 8),
        log_every=10,
    )


def _batch(gen: torch.Generator) -> TensorDict:
    term = torch.rand(B, 1, generator=gen) < 0.3
    return TensorDict(
        {
            "observation": torch.randn(B, S, generator=gen),
            "action": torch.rand(B, A, generator=gen) * 2 - 1,
            ("next", "observation"): torch.randn(B, S, generator=gen),
            ("next", "reward"): torch.randn(B, 1, generator=gen),
            ("next", "terminated"): term,
            ("next", "done"): term,
        },
        batch_size=[B],
    )


def test_actor_is_squashed_into_the_control_range() -> None:
    torch.manual_seed(0)
    low, high = torch.tensor([-1.0, 0.0, -3.0]), torch.tensor([1.0, 0.5, 3.0])
    learner = DDPGLearner(S, A, low, high, _settings(), gamma=GAMMA)
    with torch.no_grad():
        for p in learner.actor.parameters():
            p.mul_(50)  # saturate the tanh
        out = learner.actor(torch.randn(200, S) * 10)
    assert out.shape == (200, A)
    assert (out >= low).all() and (out <= high).all()
    assert (out.amax(0) - high).abs().max() < 1e-3 and (out.amin(0) - low).abs().max() < 1e-3


def test_update_is_ddpg_by_hand() -> None:
    torch.manual_seed(0)
    low, high = -torch.ones(A), torch.ones(A)
    learner = DDPGLearner(S, A, low, high, _settings(), gamma=GAMMA)
    actor, critic = copy.deepcopy(learner.actor), copy.deepcopy(learner.critic)
    actor_t, critic_t = copy.deepcopy(actor), copy.deepcopy(critic)  # targets start as copies
    a_opt = torch.optim.Adam(actor.parameters(), lr=1e-2)
    c_opt = torch.optim.Adam(critic.parameters(), lr=2e-2)
    gen = torch.Generator().manual_seed(1)
    for _ in range(3):
        batch = _batch(gen)
        got = learner.update(batch.clone())
        got_actor_loss, got_value_loss = got["losses/policy_loss"], got["losses/value_loss"]

        obs, act = batch["observation"], batch["action"]
        nobs, rew = batch["next", "observation"], batch["next", "reward"]
        alive = (~batch["next", "terminated"]).float()
        with torch.no_grad():
            y = rew + GAMMA * alive * critic_t(nobs, actor_t(nobs))
        value_loss = (critic(obs, act) - y).pow(2).mean()
        actor_loss = -critic(obs, actor(obs)).mean()
        c_opt.zero_grad()
        a_opt.zero_grad()
        value_loss.backward()
        grads = torch.autograd.grad(actor_loss, list(actor.parameters()))
        for p, g in zip(actor.parameters(), grads):
            p.grad = g  # the actor's gradient only: the critic is held fixed in its loss
        c_opt.step()
        a_opt.step()
        with torch.no_grad():
            for net, tgt in ((actor, actor_t), (critic, critic_t)):
                for p, pt in zip(net.parameters(), tgt.parameters()):
                    pt.lerp_(p, TAU)

        assert got_value_loss == pytest.approx(float(value_loss.detach()), rel=1e-5)
        assert got_actor_loss == pytest.approx(float(actor_loss.detach()), rel=1e-5)
        for mine, ref in ((learner.actor, actor), (learner.critic, critic)):
            for p, q in zip(mine.parameters(), ref.parameters()):
                torch.testing.assert_close(p, q, rtol=1e-5, atol=1e-6)
    # the targets moved by Polyak averaging toward the updated networks, not copied from them
    loss = learner.loss
    for targets, ref in (
        (loss.target_actor_network_params, actor_t),
        (loss.target_value_network_params, critic_t),
    ):
        ref_params = dict(ref.named_parameters())
        got = {k.removeprefix("module."): v for k, v in targets.flatten_keys().items()}
        assert got.keys() == ref_params.keys()
        for name, value in got.items():
            torch.testing.assert_close(value, ref_params[name], rtol=1e-5, atol=1e-6)
