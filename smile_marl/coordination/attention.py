"""ATTENTION (SMILE eq. 2–3): a dense, learned, state-dependent coordination graph.

For every agent, ``f_i = F_in(s_i) ∈ R^b``. For every pair ``(i, j)``, the joint feature
``⟨f_i, f_j⟩`` (concatenation) goes to an attention MLP, ``K_ij ∈ R^h``, and a value MLP,
``V_ij ∈ R^m``. Then

    Att(i, j) = exp(K_iiᵀ K_ij) / Σ_k exp(K_iiᵀ K_ik)           (eq. 2)
    ŝ_i = concat_j(Att(i, j) · V_ij) ⊕ s_g                      (eq. 3)

and the DoI is ``Att``. Cost: ``n²`` pairs through two MLPs, O(n²).

Shapes: ``(joint, observation) [*B, n, L + G] → (joint, enhanced_observation) [*B, n, n·m + G]``
(``[*B, n, L + n·m + G]`` with ``local_skip``), ``(joint, doi) [*B, n, n]`` (rows sum to 1).

Parameters are per agent by default (agent ``i``'s ``F_in`` encodes ``s_i``; agent ``i``'s
attention and value MLPs read the pairs ``(i, ·)``), as batched weights; ``share_params=True``
uses one set for all agents, with a one-hot agent id appended to ``s_i`` (``agent_id=True``) so
that shared networks can still tell agents apart.

Example:
    >>> import torch
    >>> from smile_marl import coordination
    >>> m = coordination.make("attention", n_agents=6, local_dim=2, global_dim=5, value_dim=4)
    >>> enhanced, doi = m.coordinate(torch.randn(10, 6, 7))
    >>> enhanced.shape, doi.shape, bool(torch.allclose(doi.sum(-1), torch.ones(10, 6)))
    (torch.Size([10, 6, 29]), torch.Size([10, 6, 6]), True)
"""

from __future__ import annotations

import math

import torch

from smile_marl.coordination.base import CoordinationModule
from smile_marl.coordination.configs import AttentionConfig
from smile_marl.coordination.nets import AgentMLP

__all__ = ["Attention", "AttentionConfig"]


class Attention(CoordinationModule):
    """ATTENTION coordination (eq. 2–3); see the module docstring."""

    config_cls = AttentionConfig

    def __init__(self, config: AttentionConfig) -> None:
        super().__init__(config)
        c = config
        n_params = None if c.share_params else c.n_agents
        in_dim = c.local_dim + (c.n_agents if c.agent_id else 0)
        self.encoder = AgentMLP(in_dim, c.feature_dim, hidden=c.hidden, n_agents=n_params)
        self.key_net = AgentMLP(2 * c.feature_dim, c.key_dim, hidden=c.hidden, n_agents=n_params)
        self.value_net = AgentMLP(
            2 * c.feature_dim, c.value_dim, hidden=c.hidden, n_agents=n_params
        )
        self.register_buffer("agent_ids", torch.eye(c.n_agents), persistent=False)

    @property
    def enhanced_dim(self) -> int:
        skip = self.local_dim if self.config.local_skip else 0
        return skip + self.n_agents * self.config.value_dim + self.global_dim

    def _enhanced(self, s: torch.Tensor, blocks: torch.Tensor, g: torch.Tensor) -> torch.Tensor:
        """``[s_i ⊕] blocks_i ⊕ s_g`` (``s_i`` with ``local_skip``); ``blocks`` is agent-major
        ``[n, M, n·m]`` over the ``M`` flattened batch entries of ``s`` and ``g``."""
        lead, m = s.shape[:-2], blocks.shape[1]
        flat = [s.reshape(m, *s.shape[-2:])] if self.config.local_skip else []
        out = torch.cat([*flat, blocks.transpose(0, 1), g.reshape(m, *g.shape[-2:])], dim=-1)
        return out.reshape(*lead, *out.shape[-2:])

    def attention_parameters(self) -> list[torch.nn.Parameter]:
        return list(self.parameters())

    def features(self, s: torch.Tensor) -> torch.Tensor:
        """``F_in``: ``[*B, n, L] → [*B, n, b]``."""
        if self.config.agent_id:
            ids = self.agent_ids.to(s.dtype).expand(*s.shape[:-1], self.n_agents)
            s = torch.cat([s, ids], dim=-1)
        return self.encoder(s.unsqueeze(-2)).squeeze(-2)

    def keys_values(self, f: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Pairs ``⟨f_i, f_j⟩`` → (``K`` ``[*B, n, n, h]``, ``V`` ``[*B, n, n, m]``)."""
        lead, n = f.shape[:-2], self.n_agents
        K, V = self._pair_nets(self._pairs(f.reshape(math.prod(lead), n, f.shape[-1])))
        return tuple(x.transpose(0, 1).reshape(*lead, n, n, x.shape[-1]) for x in (K, V))

    def _pairs(self, f: torch.Tensor, support: torch.Tensor | None = None) -> torch.Tensor:
        """Agent-major joint features ``[n(i), M, K, 2b]`` from ``f`` ``[M, n, b]``: every ``j``
        (``K = n``), or ``j ∈ support[i]`` (``K = k + 1``), built once for both pair MLPs."""
        n, m, b = f.shape[1], f.shape[0], f.shape[-1]
        fa = f.transpose(0, 1)  # [n, M, b]
        fj = f.unsqueeze(0).expand(n, m, n, b) if support is None else fa[support].transpose(1, 2)
        return torch.cat([fa.unsqueeze(2).expand_as(fj), fj], dim=-1)

    def _pair_nets(self, pairs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``K`` ``[n, M, K, h]`` and ``V`` ``[n, M, K, m]`` of agent-major pairs (no layout
        change: both MLPs read the same contiguous ``[n, M·K, 2b]`` block)."""
        n, m, k, w = pairs.shape
        x = pairs.reshape(n, m * k, w)
        K, V = self.key_net.forward_agent_major(x), self.value_net.forward_agent_major(x)
        return K.view(n, m, k, K.shape[-1]), V.view(n, m, k, V.shape[-1])

    def attention(self, K: torch.Tensor) -> torch.Tensor:
        """Eq. 2: ``softmax_j(K_iiᵀ K_ij)``, ``[*B, n, n, h] → [*B, n, n]``."""
        lead, n = K.shape[:-3], self.n_agents
        K = K.reshape(math.prod(lead), n, n, K.shape[-1]).transpose(0, 1)
        return self._attention(K).transpose(0, 1).reshape(*lead, n, n)

    def _attention(self, K: torch.Tensor) -> torch.Tensor:
        """Eq. 2 in the agent-major layout: ``K`` ``[n(i), M, n(j), h] → [n(i), M, n(j)]``."""
        k_ii = torch.diagonal(K, dim1=0, dim2=2).permute(2, 0, 1)  # [n, M, h]: K_ii
        logits = (k_ii.unsqueeze(2) * K).sum(-1) / self.config.temperature
        return torch.softmax(logits, dim=-1)

    def _flat_features(self, s: torch.Tensor) -> torch.Tensor:
        """``F_in`` over the ``M`` flattened batch entries: ``[*B, n, L] → [M, n, b]``."""
        f = self.features(s)
        return f.reshape(math.prod(s.shape[:-2]), self.n_agents, f.shape[-1])

    def coordinate(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        s, g = self.split(obs)
        n, lead = self.n_agents, obs.shape[:-2]
        K, V = self._pair_nets(self._pairs(self._flat_features(s)))  # [n, M, n, ·]
        att = self._attention(K)  # eq. 2, [n(i), M, n(j)]
        blocks = (att.unsqueeze(-1) * V).flatten(-2)  # eq. 3: concat_j Att(i,j)·V_ij
        return self._enhanced(s, blocks, g), att.transpose(0, 1).reshape(*lead, n, n)

    def coordinate_on(
        self, obs: torch.Tensor, support: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Eq. 2–3 restricted to a sparse support: agent ``i`` attends only to ``support[i]``.

        ``support`` is ``[n, k + 1]`` agent indices with ``support[i, 0] == i``. Only these
        ``n·(k + 1)`` pairs go through the MLPs (O(n·k)); ``Att`` and ``ŝ`` are scattered back to
        the dense layout (zero off the support), so shapes equal :meth:`coordinate`'s.
        """
        s, g = self.split(obs)
        n, lead = self.n_agents, obs.shape[:-2]
        f = self._flat_features(s)
        K, V = self._pair_nets(self._pairs(f, support))  # [n, M, k+1, ·]
        logits = (K[:, :, :1, :] * K).sum(-1) / self.config.temperature  # K_ii is slot 0
        att_s = torch.softmax(logits, dim=-1)  # [n, M, k+1]
        idx = support[:, None, :].expand(att_s.shape)
        att = att_s.new_zeros(n, f.shape[0], n).scatter(-1, idx, att_s)
        m = V.shape[-1]
        weighted = att_s.unsqueeze(-1) * V
        blocks = weighted.new_zeros(n, f.shape[0], n, m)
        blocks = blocks.scatter(-2, idx.unsqueeze(-1).expand(*idx.shape, m), weighted)
        return self._enhanced(s, blocks.flatten(-2), g), att.transpose(0, 1).reshape(*lead, n, n)
