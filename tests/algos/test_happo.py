"""HAPPO: its clipped objective weighted by the earlier agents' ratios (by hand), the factor
of each agent in the drawn order, one optimiser per agent that moves only that agent, the
settings it refuses, and a run of every DoI method."""

from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict

from smile_marl.algos import train
from smile_marl.algos.build import build_modules, make_training_env
from smile_marl.algos.config import derive
from smile_marl.algos.happo import HAPPOUpdate, happo_surrogate

pytestmark = pytest.mark.torchrl
G = "joint"


def test_the_weighted_clipped_objective_by_hand() -> None:
    ratio = torch.tensor([1.5, 0.5, 1.0])
    advantage = torch.tensor([1.0, -1.0, 2.0])
    factor = torch.tensor([2.0, 1.0, 0.5])
    # min(1.5·1, 1.2·1)·2 = 2.4; min(0.5·−1, 0.8·−1)·1 = −0.8; min(2, 2)·0.5 = 1
    expected = -(2.4 - 0.8 + 1.0) / 3
    assert float(happo_surrogate(ratio, advantage, factor, 0.2)) == pytest.approx(expected)


def _fixed_batch(tiny_cfg, doi: str, N: int = 64, *more: str):
    """HAPPO's modules for Hopper and a fixed batch: random observations and actions, their
    log-probabilities under the initial policy, a team advantage and value target."""
    torch.manual_seed(0)
    cfg = tiny_cfg("env=hopper", f"doi={doi}", "algo=happo", "algo.epochs=2",
                   "algo.minibatch_size=32", "algo.lr=0.01", *more)  # fmt: skip
    s = derive(cfg)
    env = make_training_env(s)
    mods = build_modules(s, env)
    base = env.base_env if hasattr(env, "base_env") else env
    n, L, A, g_ = base.n_group_agents, base.agent_obs_dim, base.agent_action_dim, base.group
    g = torch.Generator().manual_seed(1)
    adv = torch.randn(N, 1, 1, generator=g).expand(N, n, 1)
    data = TensorDict(
        {
            (g_, "observation"): torch.randn(N, n, L, generator=g),
            "state": torch.randn(N, base.layout.state_dim, generator=g),
            (g_, "action"): torch.randn(N, n, A, generator=g),
            (g_, "advantage"): adv.clone(),
            (g_, "value_target"): torch.randn(N, n, 1, generator=g),
        },
        batch_size=[N],
    )
    with torch.no_grad():
        lp, _, _ = mods.loss._get_cur_log_prob(data)
    data.set((g_, "action_log_prob"), lp)
    updater = HAPPOUpdate(
        loss=mods.loss,
        coord=mods.coordination,
        actor_params=list(mods.policy.parameters()),
        critic_params=list(mods.critic.parameters()),
        s=s,
        generator=torch.Generator().manual_seed(2),
        head=mods.head,
    )
    assert updater.head is mods.head  # one agent's head alone per step
    return mods, updater, data, n


def _agent_slices(mods, agent: int) -> list[torch.Tensor]:
    """Agent ``agent``'s slice of every per-agent tensor of the policy's head."""
    return [p.detach()[agent].clone() for p in mods.head.parameters()]


@pytest.mark.parametrize(
    ("doi", "more"),
    [
        ("none", ()),
        ("apodt", ()),
        ("podt", ("env.partition=[[thigh_joint,leg_joint],[foot_joint]]",)),
    ],
)
def test_one_agents_log_probabilities_alone_equal_the_whole_policys(tiny_cfg, doi, more) -> None:
    mods, updater, data, n = _fixed_batch(tiny_cfg, doi, 64, *more)
    with torch.no_grad():
        lp, dist, _ = mods.loss._get_cur_log_prob(data)
        entropy = dist.entropy()
        for agent in range(n):
            alone, ent = updater.agent_log_prob(data, agent)
            assert torch.allclose(alone, lp[:, agent], atol=1e-5), agent
            assert torch.allclose(ent, entropy[:, agent], atol=1e-5), agent


def test_each_agent_moves_only_its_own_head(tiny_cfg) -> None:
    mods, updater, data, n = _fixed_batch(tiny_cfg, "none")
    before = [_agent_slices(mods, a) for a in range(n)]
    advantage = data.get((G, "advantage"))[:, 0, 0]
    updater.update_agent(data, 1, torch.ones(data.shape[0]), advantage)
    after = [_agent_slices(mods, a) for a in range(n)]
    for a in range(n):
        same = all(torch.equal(x, y) for x, y in zip(before[a], after[a], strict=True))
        assert same == (a != 1), a
    # and a second agent's turn leaves agent 1 where its own turn left it (zero moments)
    updater.update_agent(data, 2, torch.ones(data.shape[0]), advantage)
    assert all(torch.equal(x, y) for x, y in zip(after[1], _agent_slices(mods, 1), strict=True))


def test_each_agents_factor_is_the_product_of_the_earlier_agents_ratios(tiny_cfg) -> None:
    mods, updater, data, n = _fixed_batch(tiny_cfg, "none")
    stats = updater(data)
    order, factors = updater.last_order, updater.last_factors
    assert sorted(order) == list(range(n)) and len(factors) == n
    assert torch.equal(factors[0], torch.ones(data.shape[0]))
    # with per-agent heads an agent's policy changes only in its own turn: the ratios under the
    # final policy are those each agent had when its turn ended
    with torch.no_grad():
        lp, _, _ = mods.loss._get_cur_log_prob(data)
    ratios = (lp - data.get((G, "action_log_prob"))).exp()  # [N, n]
    for m in range(1, n):
        by_hand = torch.ones(data.shape[0])
        for k in order[:m]:
            by_hand = by_hand * ratios[:, k]
        assert torch.allclose(factors[m], by_hand, rtol=1e-5), m
        assert not torch.allclose(factors[m], torch.ones_like(factors[m]))  # the policy moved
    per_agent = 2 * data.shape[0] // 32  # epochs × minibatches
    assert len(stats["obj"]) == n * per_agent and len(stats["crit"]) == per_agent
    assert all(math.isfinite(v) for v in stats["kl"])


def test_the_order_is_drawn_anew_each_iteration(tiny_cfg) -> None:
    _, updater, data, _ = _fixed_batch(tiny_cfg, "none")
    orders = set()
    for _ in range(6):
        updater(data)
        orders.add(tuple(updater.last_order))
    assert len(orders) > 1


@pytest.mark.parametrize(
    ("override", "needle"),
    [
        ("algo.model.share_params=true", "config algo.model.share_params: expected false"),
        ("algo.model.critic=decentralized", "config algo.model.critic: expected centralized"),
        ("env.view=robot", "config env.view: expected joints with algo=happo"),
    ],
)
def test_happo_refuses_what_it_cannot_be_in_one_line(tiny_cfg, override, needle) -> None:
    more = ("doi=none",) if override.startswith("env.view") else ()
    with pytest.raises(ValueError, match=needle) as err:
        derive(tiny_cfg("env=hopper", "algo=happo", override, *more))
    assert "\n" not in str(err.value)


@pytest.mark.integration
@pytest.mark.parametrize("doi", ["none", "podt", "apodt"])
def test_happo_trains_with_each_doi_method(tiny_cfg, doi) -> None:
    out = train.run(tiny_cfg("env=hopper", "algo=happo", f"doi={doi}"))
    assert out["frames"] == 1536 and math.isfinite(out["mean"])


_KILLER = """
import os, signal, sys
from smile_marl.algos import happo, train

real, calls = happo.HAPPOUpdate.update_agent, {"n": 0}

def update_agent(self, *args):
    calls["n"] += 1
    if calls["n"] == 8:  # iteration 3's second agent: after iteration 2's checkpoint
        os.kill(os.getpid(), signal.SIGKILL)
    return real(self, *args)

happo.HAPPOUpdate.update_agent = update_agent
sys.argv = ["smile-train", *sys.argv[1:]]
train.main()
"""


@pytest.mark.integration
def test_a_sigkilled_happo_run_resumes_to_the_unbroken_run_bit_for_bit(tmp_path) -> None:
    import signal
    import subprocess
    import sys

    from tests.runs.helpers import metric_rows, smile_train_here
    from tests.tiny import tiny_settings

    args = [*tiny_settings(), "env=hopper", "algo=happo", "doi=apodt"]
    cut, whole = tmp_path / "cut", tmp_path / "whole"
    killed = subprocess.run(
        [sys.executable, "-c", _KILLER, *args, f"run_dir={cut}"],
        capture_output=True, text=True, timeout=600, cwd=tmp_path,
    )  # fmt: skip
    assert killed.returncode == -signal.SIGKILL, killed.stderr[-3000:]
    assert len(metric_rows(cut)) == 2 and not (cut / "eval.json").exists()
    out = smile_train_here(*args, f"run_dir={cut}", "resume=true", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    out = smile_train_here(*args, f"run_dir={whole}", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    assert metric_rows(cut) == metric_rows(whole)
    assert (cut / "eval.json").read_text() == (whole / "eval.json").read_text()
