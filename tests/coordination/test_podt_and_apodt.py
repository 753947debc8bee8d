"""PODT's online predictor and running graph; A-PODT's gradient mixing (eq. 5)."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from smile_marl import coordination

N, L, G = 4, 2, 3


def _td(obs: torch.Tensor, act: torch.Tensor, nxt: torch.Tensor) -> TensorDict:
    return TensorDict(
        {
            ("joint", "observation"): obs,
            ("joint", "action"): act,
            ("next", "joint", "observation"): nxt,
        },
        batch_size=[obs.shape[0]],
    )


def _transitions(batch: int, generator: torch.Generator) -> TensorDict:
    """Synthetic joint dynamics: agent 1's next state copies agent 0's action; agent 2's is pure
    noise; agent 3 keeps its own state; agent 0 follows agent 3."""
    obs = torch.randn(batch, N, L + G, generator=generator)
    act = torch.rand(batch, N, 1, generator=generator) * 2 - 1
    nxt = torch.randn(batch, N, L + G, generator=generator)
    nxt[:, 1, :L] = act[:, 0]  # predictable from agent 0's action
    nxt[:, 3, :L] = obs[:, 3, :L]  # predictable from agent 3's own state
    nxt[:, 0, :L] = obs[:, 3, :L]  # predictable by agent 3
    return _td(obs, act, nxt)


def test_podt_learns_who_is_predictable_and_links_to_who_is_not() -> None:
    torch.manual_seed(0)
    gen = torch.Generator().manual_seed(0)
    podt = coordination.make("podt", n_agents=N, local_dim=L, global_dim=G, top_k=1, ema=1.0)
    opt = torch.optim.Adam(podt.predictor.parameters(), lr=3e-3)
    first = None
    for _ in range(400):
        td = _transitions(256, gen)
        loss = podt.predictor_loss(td)
        first = float(loss.detach()) if first is None else first
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert float(loss.detach()) < 0.8 * first
    err = podt.update_doi(_transitions(2048, gen))
    # Agent 0 predicts agent 1 (its action sets it) far better than agent 2 (noise).
    assert err[0, 1] < 0.3 * err[0, 2]
    # Agent 3 predicts agent 0 (which copies agent 3) better than agent 2.
    assert err[3, 0] < 0.3 * err[3, 2]
    # So agent 0's single link goes to an agent it cannot predict, never to agent 1.
    assert podt.graph()[0, 1] == 0 and podt.graph()[0].sum() == 2


def test_podt_decision_time_reads_no_future() -> None:
    podt = coordination.make("podt", n_agents=N, local_dim=L, global_dim=G)
    assert all("next" not in (k if isinstance(k, tuple) else (k,)) for k in podt.in_keys)
    td = _transitions(16, torch.Generator().manual_seed(1))
    before = podt(td.clone())["joint", "enhanced_observation"]
    td2 = td.clone()
    td2["next", "joint", "observation"] += 100.0  # a different future…
    after = podt(td2)["joint", "enhanced_observation"]
    torch.testing.assert_close(before, after)  # …changes nothing until update_doi


def test_running_estimate_is_an_ema_and_survives_a_state_dict_round_trip() -> None:
    gen = torch.Generator().manual_seed(2)
    podt = coordination.make("podt", n_agents=N, local_dim=L, global_dim=G, ema=0.25)
    e1 = podt.update_doi(_transitions(128, gen))
    torch.testing.assert_close(podt.error_estimate, e1)
    e2 = podt.update_doi(_transitions(128, gen))
    torch.testing.assert_close(podt.error_estimate, 0.75 * e1 + 0.25 * e2)
    clone = coordination.make("podt", n_agents=N, local_dim=L, global_dim=G, ema=0.25)
    clone.load_state_dict(podt.state_dict())
    torch.testing.assert_close(clone.graph(), podt.graph())
    obs = torch.randn(3, N, L + G)
    torch.testing.assert_close(clone.coordinate(obs)[0], podt.coordinate(obs)[0])


def test_compact_layout_holds_the_same_information_as_dense() -> None:
    dense = coordination.make("podt", n_agents=N, local_dim=L, global_dim=G, top_k=2)
    compact = coordination.make(
        "podt", n_agents=N, local_dim=L, global_dim=G, top_k=2, layout="compact"
    )
    est = torch.rand(N, N)
    for m in (dense, compact):
        m.error_estimate.copy_(est)
        m._rebuild_graph()
    obs = torch.randn(5, N, L + G)
    d, _ = dense.coordinate(obs)
    c, _ = compact.coordinate(obs)
    blocks = d[..., : N * L].unflatten(-1, (N, L))
    for i in range(N):
        nbrs = compact.neighbors[i]
        torch.testing.assert_close(c[:, i, : 3 * L].unflatten(-1, (3, L)), blocks[:, i, nbrs])


def _apodt_and_loss(tau: float = 0.3):
    torch.manual_seed(0)
    m = coordination.make("apodt", n_agents=N, local_dim=L, global_dim=G, tau=tau, top_k=1)
    m.podt.error_estimate.copy_(torch.rand(N, N))
    m.podt._rebuild_graph()
    head = torch.nn.Linear(m.enhanced_dim, 1)
    obs = torch.randn(32, N, L + G)

    def policy_loss() -> torch.Tensor:
        return head(m.coordinate(obs)[0]).tanh().square().mean()

    return m, head, obs, policy_loss


@pytest.mark.parametrize("tau", [0.0, 0.3, 1.0])
def test_gradient_mixing_matches_separately_computed_gradients(tau: float) -> None:
    m, head, obs, policy_loss = _apodt_and_loss(tau)
    theta = m.attention_parameters()
    g_pol = torch.autograd.grad(policy_loss(), theta + list(head.parameters()))
    g_ap = torch.autograd.grad(m.alignment_loss(m.coordinate(obs)[1]), theta, allow_unused=True)
    g_ap = [torch.zeros_like(p) if g is None else g for p, g in zip(theta, g_ap)]
    assert any(g.abs().sum() > 0 for g in g_ap)
    policy_loss().backward()
    m.mix_gradients(obs)
    for p, gp, ga in zip(theta, g_pol, g_ap):
        torch.testing.assert_close(p.grad, (1 - tau) * gp + tau * ga)
    for p, gp in zip(head.parameters(), g_pol[len(theta) :]):
        torch.testing.assert_close(p.grad, gp)  # other parameters: the plain policy gradient
    assert all(p.grad is None for p in m.podt.parameters())  # predictors untouched


def test_matched_scale_mixes_the_two_gradients_at_the_policy_gradients_norm() -> None:
    m, _, obs, policy_loss = _apodt_and_loss(0.3)
    m.config.scale = "matched"
    theta = m.attention_parameters()
    g_pol = torch.autograd.grad(policy_loss(), theta)
    g_ap = torch.autograd.grad(m.alignment_loss(m.coordinate(obs)[1]), theta, allow_unused=True)
    g_ap = [torch.zeros_like(p) if g is None else g for p, g in zip(theta, g_ap)]

    def norm(gs):
        return torch.sqrt(sum(g.square().sum() for g in gs))

    factor = norm(g_pol) / norm(g_ap)
    assert not torch.isclose(factor, torch.tensor(1.0))  # the raw scales differ
    policy_loss().backward()
    m.mix_gradients(obs)
    for p, gp, ga in zip(theta, g_pol, g_ap):
        torch.testing.assert_close(p.grad, 0.7 * gp + 0.3 * factor * ga)
    with pytest.raises(ValueError, match="scale='raw'"):
        m.single_pass_alignment(m.coordinate(obs)[1], None)
    with pytest.raises(ValueError, match="scale must be 'raw' or 'matched'"):
        coordination.make("apodt", n_agents=N, local_dim=L, global_dim=G, scale="norm")


def test_alignment_loss_is_the_frobenius_distance_to_the_row_normalised_podt_graph() -> None:
    m, _, obs, _ = _apodt_and_loss()
    _, w_a = m.coordinate(obs)
    w_p = m.podt.graph() / m.podt.graph().sum(-1, keepdim=True)
    expected = torch.linalg.matrix_norm(w_a - w_p).mean()
    torch.testing.assert_close(m.alignment_loss(w_a), expected)
    torch.testing.assert_close(w_p.sum(-1), torch.ones(N))


def test_alignment_training_pulls_attention_toward_the_podt_graph() -> None:
    m, _, obs, _ = _apodt_and_loss(tau=1.0)
    opt = torch.optim.Adam(m.attention_parameters(), lr=1e-2)
    start = float(m.alignment_loss(m.coordinate(obs)[1]).detach())
    for _ in range(150):
        opt.zero_grad()
        m.mix_gradients(obs)
        opt.step()
    assert float(m.alignment_loss(m.coordinate(obs)[1]).detach()) < 0.5 * start


def test_sparse_support_equals_dense_attention_masked_to_the_podt_graph() -> None:
    torch.manual_seed(0)
    dense = coordination.make("attention", n_agents=N, local_dim=L, global_dim=G)
    sparse = coordination.make(
        "apodt", n_agents=N, local_dim=L, global_dim=G, top_k=1, support="podt"
    )
    sparse.attention.load_state_dict(dense.state_dict())
    sparse.podt.error_estimate.copy_(torch.rand(N, N))
    sparse.podt._rebuild_graph()
    obs = torch.randn(6, N, L + G)
    enhanced, att = sparse.coordinate(obs)
    mask = sparse.podt.graph() > 0
    # Reference: dense attention logits, softmax restricted to the PODT support.
    s, g = dense.split(obs)
    K, V = dense.keys_values(dense.features(s))
    k_ii = torch.diagonal(K, dim1=-3, dim2=-2).transpose(-1, -2)
    logits = (k_ii.unsqueeze(-2) * K).sum(-1).masked_fill(~mask, float("-inf"))
    ref = torch.softmax(logits, -1)
    torch.testing.assert_close(att, ref)
    torch.testing.assert_close(enhanced, torch.cat([(ref.unsqueeze(-1) * V).flatten(-2), g], -1))
    assert ((att > 0).sum(-1) == 2).all()


def _switching(batch: int, generator: torch.Generator) -> TensorDict:
    """Agent 2 keeps its own state when agent 0's first feature is negative and jumps at random
    when it is positive: who is unpredictable depends on the state."""
    obs = torch.randn(batch, N, L + G, generator=generator)
    act = torch.rand(batch, N, 1, generator=generator) * 2 - 1
    nxt = obs.clone()
    noisy = obs[:, 0, 0] > 0
    nxt[noisy, 2, :L] = 3 * torch.randn(int(noisy.sum()), L, generator=generator)
    return _td(obs, act, nxt)


@pytest.mark.parametrize("support", ["dense", "podt"])
def test_transition_target_rows(support: str) -> None:
    torch.manual_seed(0)
    m = coordination.make(
        "apodt",
        n_agents=N,
        local_dim=L,
        global_dim=G,
        top_k=2,
        support=support,
        target="transition",
    )
    td = _switching(64, torch.Generator().manual_seed(1))
    w_p = m.transition_target(td)
    assert w_p.shape == (64, N, N)
    torch.testing.assert_close(w_p.sum(-1), torch.ones(64, N))
    size = N if support == "dense" else 3
    torch.testing.assert_close(torch.diagonal(w_p, dim1=-2, dim2=-1), torch.full((64, N), 1 / size))
    if support == "podt":
        off = torch.ones(N, N, dtype=torch.bool)
        off.scatter_(1, m.podt.neighbors, False)
        assert (w_p[:, off] == 0).all()
    with pytest.raises(ValueError, match="target='transition' needs the TensorDict"):
        m.mix_gradients(td["joint", "observation"])


def test_transition_target_makes_attention_state_dependent() -> None:
    """Trained toward per-transition PODT errors, agent 0 attends to agent 2 more in the states
    where agent 2 is unpredictable; with the running target, the attention cannot tell them."""
    results = {}
    for target in ("transition", "running"):
        torch.manual_seed(0)
        m = coordination.make(
            "apodt",
            n_agents=N,
            local_dim=L,
            global_dim=G,
            top_k=N - 1,
            target=target,
            tau=1.0,
            hidden=(32,),
        )
        opt_p = torch.optim.Adam(m.predictor_parameters(), lr=3e-3)
        opt_a = torch.optim.Adam(m.attention_parameters(), lr=3e-3)
        gen = torch.Generator().manual_seed(2)
        for _ in range(150):
            td = _switching(128, gen)
            opt_p.zero_grad()
            m.predictor_loss(td).backward()
            opt_p.step()
            m.update_doi(td)
            opt_a.zero_grad()
            m.mix_gradients(td)  # tau = 1: the alignment gradient alone
            opt_a.step()
        td = _switching(2000, torch.Generator().manual_seed(3))
        with torch.no_grad():
            _, w_a = m.coordinate(td["joint", "observation"])
        noisy = td["joint", "observation"][:, 0, 0] > 0
        results[target] = float(w_a[noisy, 0, 2].mean() - w_a[~noisy, 0, 2].mean())
    assert results["transition"] > 0.1, results
    assert abs(results["running"]) < 0.05, results
