"""The per-joint off-policy rules' pieces: agents' observations from replayed robot states,
action ranges with a partition's padding, the tanh-Gaussian's log-probability, Polyak targets,
and one MATD3/MASAC update driving each DoI method's hooks."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from tensordict import TensorDict  # noqa: E402

from smile_marl.algos.joint_learners import polyak_  # noqa: E402
from smile_marl.algos.joint_nets import (  # noqa: E402
    CentralQ,
    GaussianJointHead,
    JointActionSpace,
    JointObservations,
)
from smile_marl.algos.rule_configs import MASACSettings, MATD3Settings  # noqa: E402
from smile_marl.envs.batched import BatchedJointsEnv  # noqa: E402

pytestmark = pytest.mark.torchrl

HOPPER_PAIRS = [["thigh_joint", "leg_joint"], ["foot_joint"]]  # a padded partition


def _env(env_id: str = "smile/HopperJoints-v0", **kw) -> BatchedJointsEnv:
    return BatchedJointsEnv(env_id, 3, seed=0, nthread=1, **kw)


@pytest.mark.parametrize(
    ("env_id", "kw"),
    [
        ("smile/HalfCheetahJoints-v0", {}),
        ("smile/HopperJoints-v0", {"partition": HOPPER_PAIRS}),
        ("smile/Walker2dJoints-v0", {"obs_k": 1}),
    ],
)
def test_agent_observations_from_robot_states_are_the_envs(env_id, kw) -> None:
    env = _env(env_id, **kw)
    env.reset()
    rng = np.random.default_rng(0)
    for _ in range(5):
        env.step(rng.uniform(-1, 1, (3, env.n_agents * env.action_width)))
    state = env.state()
    want = env.layout.agent_observations(state)
    got = JointObservations(env.layout)(torch.as_tensor(state, dtype=torch.float32))
    assert got.shape == (3, env.n_agents, env.layout.obs_dim)
    assert np.array_equal(got.numpy(), want)


def test_a_partitions_padding_is_zero_and_left_out_of_the_critic() -> None:
    env = _env(partition=HOPPER_PAIRS)
    space = JointActionSpace(env)
    assert (space.n_agents, space.width, space.n_real) == (2, 2, 3)
    assert space.real.tolist() == [[1.0, 1.0], [1.0, 0.0]]
    squashed = space.squash(torch.full((4, 2, 2), 50.0))
    assert squashed[..., 1, 1].abs().max() == 0 and torch.allclose(squashed[0, 0], space.high[0])
    q = CentralQ(env.layout.state_dim, space, [8])
    state = torch.randn(4, env.layout.state_dim)
    a = torch.randn(4, 2, 2)
    b = a.clone()
    b[..., 1, 1] = 123.0  # the padding entry: no actuator reads it, nor does the critic
    assert torch.equal(q(state, a), q(state, b))
    # the env steps with the flat [n·A] action: the padding entry is ignored there too
    env.reset()
    s1 = env.step(a[:3].flatten(-2).numpy().astype(np.float64)).state
    env2 = _env(partition=HOPPER_PAIRS)
    env2.reset()
    s2 = env2.step(b[:3].flatten(-2).numpy().astype(np.float64)).state
    assert np.array_equal(s1, s2)


def test_the_tanh_gaussians_log_probability_by_hand() -> None:
    env = _env(partition=HOPPER_PAIRS)
    space = JointActionSpace(env)
    head = GaussianJointHead(5, space, [8], share=False)
    x = torch.randn(6, 2, 5)
    torch.manual_seed(3)
    action, log_prob = head.sample(x)
    loc, scale = (t.detach() for t in head(x))
    torch.manual_seed(3)
    u = loc + scale * torch.randn_like(loc)
    by_hand = torch.zeros(6)
    for b in range(6):
        for i, k in [(0, 0), (0, 1), (1, 0)]:  # the real entries only
            n = torch.distributions.Normal(loc[b, i, k], scale[b, i, k])
            y = math.tanh(float(u[b, i, k]))
            half = float(space.scale[i, k])
            by_hand[b] += n.log_prob(u[b, i, k]) - math.log(half * (1 - y * y) + 1e-6)
    assert torch.allclose(log_prob.squeeze(-1), by_hand, atol=1e-5)
    assert action[..., 1, 1].abs().max() == 0
    assert bool(((action >= space.low) & (action <= space.high)).all())


def test_polyak_moves_parameters_by_tau_and_copies_buffers() -> None:
    online, target = torch.nn.BatchNorm1d(3), torch.nn.BatchNorm1d(3)
    with torch.no_grad():
        online.weight.fill_(1.0)
        target.weight.fill_(0.0)
        online.running_mean.fill_(5.0)
    polyak_(target, online, 0.25)
    assert torch.allclose(target.weight, torch.full((3,), 0.25))
    assert torch.equal(target.running_mean, online.running_mean)


def _settings(method: str, **doi):
    return SimpleNamespace(method=method, doi_kwargs=doi, gamma=0.99)


def _batch(env: BatchedJointsEnv, B: int = 32) -> TensorDict:
    g = torch.Generator().manual_seed(0)
    S, R = env.layout.state_dim, env.n_agents * env.action_width
    return TensorDict(
        {
            "observation": torch.randn(B, S, generator=g),
            "action": torch.rand(B, R, generator=g) * 2 - 1,
            ("next", "observation"): torch.randn(B, S, generator=g),
            ("next", "reward"): torch.randn(B, 1, generator=g),
            ("next", "terminated"): torch.zeros(B, 1, dtype=torch.bool),
            ("next", "done"): torch.zeros(B, 1, dtype=torch.bool),
        },
        batch_size=[B],
    )


class _Latest:
    def __init__(self, batch: TensorDict) -> None:
        self.batch, self.asked = batch, []

    def latest(self, rows: int) -> TensorDict:
        self.asked.append(rows)
        return self.batch[-rows:]


@pytest.mark.parametrize("rule", ["matd3", "masac"])
def test_one_update_drives_apodts_hooks_and_its_graph_folds_every_graph_every(rule) -> None:
    from smile_marl.algos.masac import MASACLearner
    from smile_marl.algos.matd3 import MATD3Learner

    torch.manual_seed(0)
    env = _env()
    cls, d = (
        (MATD3Learner, MATD3Settings(hidden=[16], policy_frequency=1, graph_every=2, graph_batch=8))
        if rule == "matd3"
        else (MASACLearner, MASACSettings(hidden=[16], graph_every=2, graph_batch=8))
    )
    learner = cls(env, _settings("apodt"), d)
    latest = _Latest(_batch(env, 64))
    learner.bind_replay(latest)
    coord = learner.coord
    pred = [p.detach().clone() for p in coord.predictor_parameters()]
    att = [p.detach().clone() for p in coord.attention_parameters()]
    folds = int(coord.podt.updates)
    out = learner.update(_batch(env))
    assert math.isfinite(out["losses/value_loss"]) and math.isfinite(out["losses/policy_loss"])
    assert math.isfinite(out["doi/alignment_loss"]) and out["doi/alignment_loss"] > 0
    assert math.isfinite(out["doi/prediction_error"])
    assert 0 < out["doi/off_diagonal_mass"] < 1
    assert all(not torch.equal(a, b) for a, b in zip(pred, coord.predictor_parameters()))
    assert any(not torch.equal(a, b) for a, b in zip(att, coord.attention_parameters()))
    assert int(coord.podt.updates) == folds and latest.asked == []  # 1 update: no fold yet
    learner.update(_batch(env))
    assert int(coord.podt.updates) == folds + 1 and latest.asked == [8]
    if rule == "masac":
        assert out["masac/alpha"] == pytest.approx(1.0) and "losses/entropy" in out


def test_matd3s_target_actor_trails_the_actor_by_polyak() -> None:
    from smile_marl.algos.matd3 import MATD3Learner

    torch.manual_seed(0)
    env = _env()
    d = MATD3Settings(hidden=[16], policy_frequency=2, polyak_tau=0.5)
    learner = MATD3Learner(env, _settings("attention"), d)
    before = [p.detach().clone() for p in learner.target_head.parameters()]
    learner.update(_batch(env))  # a critic step only: the targets stay
    assert all(torch.equal(a, b) for a, b in zip(before, learner.target_head.parameters()))
    learner.update(_batch(env))  # the actor's step, then the targets halfway to it
    for old, new, online in zip(
        before, learner.target_head.parameters(), learner.head.parameters(), strict=True
    ):
        assert torch.allclose(new, 0.5 * old + 0.5 * online.detach(), atol=1e-6)
