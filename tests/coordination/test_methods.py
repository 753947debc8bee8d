"""Shapes, graph properties, information flow and determinism of every DoI method
(synthetic TensorDicts, no MuJoCo)."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule, TensorDictSequential

from smile_marl import coordination

N, L, G = 5, 2, 3
CHAIN = torch.diag(torch.ones(N - 1), 1) + torch.diag(torch.ones(N - 1), -1)
METHOD_KWARGS = {
    "none": {},
    "full": {},
    "physical": {"adjacency": CHAIN},
    "attention": {},
    "podt": {"top_k": 2},
    "podt_compact": {"top_k": 2, "layout": "compact"},
    "apodt": {},
    "attention_shared": {"share_params": True},
    "apodt_sparse": {"support": "podt", "top_k": 2},
}


def _make(name: str, n: int = N, **extra) -> coordination.CoordinationModule:
    method = name.split("_")[0]
    kwargs = {**METHOD_KWARGS[name], **extra}
    return coordination.make(method, n_agents=n, local_dim=L, global_dim=G, **kwargs)


def _td(*batch: int, n: int = N) -> TensorDict:
    return TensorDict(
        {("joint", "observation"): torch.randn(*batch, n, L + G)}, batch_size=list(batch)
    )


@pytest.mark.parametrize("name", list(METHOD_KWARGS))
@pytest.mark.parametrize("batch", [(), (7,), (3, 4), (0,), (2, 0)])
def test_shapes_for_any_batch_dims(name: str, batch: tuple[int, ...]) -> None:
    module = _make(name)
    td = module(_td(*batch))
    enhanced, doi = td["joint", "enhanced_observation"], td["joint", "doi"]
    assert enhanced.shape == (*batch, N, module.enhanced_dim)
    assert doi.shape == (*batch, N, N)
    assert torch.isfinite(enhanced).all() and torch.isfinite(doi).all()


def test_enhanced_widths() -> None:
    assert _make("none").enhanced_dim == L + G
    assert _make("full").enhanced_dim == N * L + G
    assert _make("podt").enhanced_dim == N * L + G
    assert _make("podt_compact").enhanced_dim == 3 * L + G
    assert _make("attention").enhanced_dim == N * 8 + G  # value_dim=8 by default


@pytest.mark.parametrize("name", ["attention", "apodt", "attention_shared"])
def test_attention_rows_sum_to_one(name: str) -> None:
    doi = _make(name)(_td(64))["joint", "doi"]
    torch.testing.assert_close(doi.sum(-1), torch.ones(64, N))
    assert (doi > 0).all()


@pytest.mark.parametrize("top_k", [0, 1, 2, N - 1])
def test_podt_rows_have_self_and_at_most_top_k_links(top_k: int) -> None:
    module = coordination.make("podt", n_agents=N, local_dim=L, global_dim=G, top_k=top_k)
    module.error_estimate.copy_(torch.rand(N, N))
    module._rebuild_graph()
    doi = module(_td(4))["joint", "doi"]
    off = doi.clone()
    off.diagonal(dim1=-2, dim2=-1).zero_()
    assert ((off != 0).sum(-1) <= top_k).all()
    assert ((off != 0).sum(-1) == top_k).all()
    assert (doi.diagonal(dim1=-2, dim2=-1) == 1).all()
    # The links are each row's top_k largest estimated errors.
    est = module.error_estimate.clone().fill_diagonal_(-1)
    for i in range(N):
        expected = set(torch.topk(est[i], top_k).indices.tolist()) if top_k else set()
        assert set(torch.nonzero(off[0, i]).flatten().tolist()) == expected


def _perturbation_effect(module, j: int) -> torch.Tensor:
    """Per agent i: does perturbing agent j's local state change ŝ_i?  [n] bool."""
    obs = torch.randn(8, N, L + G)
    base, _ = module.coordinate(obs)
    bumped = obs.clone()
    bumped[:, j, :L] += 1.0
    out, _ = module.coordinate(bumped)
    return (out - base).abs().amax(dim=(0, 2)) > 0


@pytest.mark.parametrize("name", ["none", "physical", "podt", "podt_compact", "full"])
def test_information_flows_only_along_the_graph(name: str) -> None:
    module = _make(name)
    if name.startswith("podt"):
        module.error_estimate.copy_(torch.rand(N, N))
        module._rebuild_graph()
    w = module.coordinate(torch.randn(1, N, L + G))[1][0]
    for j in range(N):
        changed = _perturbation_effect(module, j)
        for i in range(N):
            assert bool(changed[i]) == bool(w[i, j] != 0), (name, i, j)


def test_independent_agents_see_no_one_else() -> None:
    module = _make("none")
    for j in range(N):
        changed = _perturbation_effect(module, j)
        assert changed.tolist() == [i == j for i in range(N)]


def test_attention_is_dense_and_state_dependent() -> None:
    module = _make("attention")
    for j in range(N):
        assert _perturbation_effect(module, j).all()
    d1 = module.coordinate(torch.randn(1, N, L + G))[1]
    d2 = module.coordinate(torch.randn(1, N, L + G))[1]
    assert not torch.allclose(d1, d2)


def _mlp_of_agent(mlp: torch.nn.Module, i: int, x: torch.Tensor) -> torch.Tensor:
    """Agent ``i``'s MLP of an AgentMLP (or the shared one), applied to a vector, layer by layer."""
    for layer in mlp:
        if isinstance(layer, coordination.AgentLinear):
            w, b = (layer.weight, layer.bias) if layer.n_agents is None else (
                layer.weight[i], layer.bias[i])  # fmt: skip
            x = x @ w + b
        else:
            x = layer(x)
    return x


@pytest.mark.parametrize(
    "kwargs",
    [{}, {"share_params": True}, {"hidden": (8, 4), "local_skip": True}, {"temperature": 2.0}],
)
def test_attention_computes_eq_2_and_3_pair_by_pair(kwargs) -> None:
    """The batched attention against eq. 2–3 written out for every agent i and every pair (i, j)."""
    torch.manual_seed(0)
    m = coordination.make("attention", n_agents=N, local_dim=L, global_dim=G, **kwargs)
    obs = torch.randn(2, 3, N, L + G)
    enhanced, att = m.coordinate(obs)
    c = m.config
    for idx in [(0, 0), (1, 2)]:
        o = obs[idx]
        s, g = o[:, :L], o[:, L:]
        f = []
        for i in range(N):
            x = torch.cat([s[i], torch.eye(N)[i]]) if c.agent_id else s[i]
            f.append(_mlp_of_agent(m.encoder, i, x))
        for i in range(N):
            K = [_mlp_of_agent(m.key_net, i, torch.cat([f[i], f[j]])) for j in range(N)]
            V = [_mlp_of_agent(m.value_net, i, torch.cat([f[i], f[j]])) for j in range(N)]
            logits = torch.stack([K[i] @ K[j] for j in range(N)]) / c.temperature
            a = torch.softmax(logits, 0)
            blocks = torch.cat([a[j] * V[j] for j in range(N)])
            want = torch.cat([s[i], blocks, g[i]] if c.local_skip else [blocks, g[i]])
            torch.testing.assert_close(att[idx][i], a)
            torch.testing.assert_close(enhanced[idx][i], want)


def test_global_state_reaches_every_agent_unchanged() -> None:
    for name in METHOD_KWARGS:
        module = _make(name)
        obs = torch.randn(4, N, L + G)
        enhanced, _ = module.coordinate(obs)
        torch.testing.assert_close(enhanced[..., -G:], obs[..., L:])


@pytest.mark.parametrize("name", list(METHOD_KWARGS))
def test_deterministic_under_a_seed(name: str) -> None:
    torch.manual_seed(0)
    a = _make(name)
    torch.manual_seed(0)
    b = _make(name)
    obs = torch.randn(6, N, L + G)
    torch.testing.assert_close(a.coordinate(obs)[0], b.coordinate(obs)[0], rtol=0, atol=0)
    torch.manual_seed(1)
    c = _make(name)
    if name.startswith(("attention", "apodt")):  # the forward pass depends on the parameters
        assert not torch.allclose(a.coordinate(obs)[0], c.coordinate(obs)[0])
    if name.startswith(("podt", "apodt")):  # the predictors are initialised from the seed too
        pa, pc = (torch.cat([p.flatten() for p in m.parameters()]) for m in (a, c))
        torch.testing.assert_close(pa, torch.cat([p.flatten() for p in b.parameters()]))
        assert not torch.allclose(pa, pc)


def test_per_agent_parameters_are_batched_weights() -> None:
    per_agent = _make("attention")
    shared = _make("attention_shared")
    n_per = sum(p.numel() for p in per_agent.parameters())
    n_shared = sum(p.numel() for p in shared.parameters())
    assert n_per > 3 * n_shared  # ~n times as many, stored as [n, in, out] tensors
    assert all(p.shape[0] == N for p in per_agent.encoder.parameters())


def test_per_agent_weights_act_on_their_own_agent() -> None:
    lin = coordination.AgentLinear(3, 2, n_agents=4)
    x = torch.randn(5, 4, 6, 3)
    y = lin(x)
    for i in range(4):
        torch.testing.assert_close(y[:, i], x[:, i] @ lin.weight[i] + lin.bias[i])


def test_works_inside_a_tensordict_sequential() -> None:
    module = _make("apodt")
    head = TensorDictModule(
        torch.nn.Linear(module.enhanced_dim, 1),
        in_keys=[("joint", "enhanced_observation")],
        out_keys=[("joint", "value")],
    )
    td = TensorDictSequential(module, head)(_td(10))
    assert td["joint", "value"].shape == (10, N, 1)


def test_diagnostics() -> None:
    eye = torch.eye(4).expand(3, 4, 4)
    d = coordination.doi_diagnostics(eye)
    assert d == {"row_entropy": 0.0, "off_diagonal_mass": 0.0, "links": 0.0}
    uniform = torch.full((3, 4, 4), 0.25)
    d = coordination.doi_diagnostics(uniform)
    assert d["row_entropy"] == pytest.approx(torch.log(torch.tensor(4.0)).item(), rel=1e-5)
    assert d["off_diagonal_mass"] == pytest.approx(0.75) and d["links"] == 0.0
    podt = torch.eye(4) + torch.diag(torch.ones(3), 1)
    assert coordination.doi_diagnostics(podt)["links"] == pytest.approx(0.75)


@pytest.mark.parametrize("name", ["attention", "apodt"])
def test_local_skip_prepends_each_agents_own_local_state(name: str) -> None:
    torch.manual_seed(0)
    plain = coordination.make(name, n_agents=4, local_dim=2, global_dim=3)
    skip = coordination.make(name, n_agents=4, local_dim=2, global_dim=3, local_skip=True)
    skip.load_state_dict(plain.state_dict())  # the same parameters: only the layout differs
    assert skip.enhanced_dim == plain.enhanced_dim + 2
    obs = torch.randn(5, 4, 5)
    (e0, w0), (e1, w1) = plain.coordinate(obs), skip.coordinate(obs)
    torch.testing.assert_close(w1, w0)
    torch.testing.assert_close(e1[..., :2], obs[..., :2])  # s_i, raw
    torch.testing.assert_close(e1[..., 2:], e0)
    with pytest.raises(ValueError, match="local_skip must be a bool"):
        coordination.make(name, n_agents=4, local_dim=2, global_dim=3, local_skip="yes")
