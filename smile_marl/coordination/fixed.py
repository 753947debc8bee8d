"""Coordination by a fixed graph: ``none`` (independent agents), ``full`` and ``physical``.

Shapes (``n`` agents, local width ``L``, global width ``G``):

=========  =============================================  ===========  =====================
method     enhanced state ``ŝ_i``                         ``M``        DoI ``[*B, n, n]``
=========  =============================================  ===========  =====================
none       ``s_i ⊕ s_g``                                  ``L + G``    the identity
full       ``concat_j(s_j) ⊕ s_g``                        ``n·L + G``  all ones
physical   ``concat_j(w_ij·s_j) ⊕ s_g``, ``w`` from the   ``n·L + G``  ``w`` (self weight on
           kinematic adjacency                                         the diagonal)
=========  =============================================  ===========  =====================

Example:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> from smile_marl import coordination
    >>> m = coordination.make("none", n_agents=6, local_dim=2, global_dim=5)
    >>> td = m(TensorDict({("joint", "observation"): torch.randn(32, 6, 7)}, batch_size=[32]))
    >>> td["joint", "enhanced_observation"].shape, td["joint", "doi"].shape
    (torch.Size([32, 6, 7]), torch.Size([32, 6, 6]))
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from smile_marl.coordination.base import CoordinationModule
from smile_marl.coordination.configs import (
    CoordinationConfig,
    FullConfig,
    IndependentConfig,
    PhysicalConfig,
)

__all__ = [
    "Full",
    "FullConfig",
    "Independent",
    "IndependentConfig",
    "Physical",
    "PhysicalConfig",
]


class Independent(CoordinationModule):
    """``ŝ_i = s_i ⊕ s_g``: each agent sees only its own joint and the root; DoI = identity."""

    config_cls = IndependentConfig
    graph_kind = "none"

    def __init__(self, config: IndependentConfig) -> None:
        super().__init__(config)
        self.register_buffer("eye", torch.eye(self.n_agents), persistent=False)

    @property
    def enhanced_dim(self) -> int:
        return self.obs_dim

    def coordinate(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        doi = self.eye.to(obs.dtype).expand(*obs.shape[:-2], self.n_agents, self.n_agents)
        return obs, doi


class _FixedGraph(CoordinationModule):
    """Eq. 1 with a constant weight matrix ``w`` (a buffer)."""

    graph_kind = "fixed"

    def __init__(self, config: CoordinationConfig, weights: torch.Tensor) -> None:
        super().__init__(config)
        self.register_buffer("weights", weights.float())

    @property
    def enhanced_dim(self) -> int:
        return self.n_agents * self.local_dim + self.global_dim

    def coordinate(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        s, g = self.split(obs)
        w = self.weights.to(obs.dtype)
        doi = w.expand(*obs.shape[:-2], self.n_agents, self.n_agents)
        return self.weighted_states(s, g, w), doi


class Full(_FixedGraph):
    config_cls = FullConfig

    def __init__(self, config: FullConfig) -> None:
        super().__init__(config, torch.ones(config.n_agents, config.n_agents))


class Physical(_FixedGraph):
    config_cls = PhysicalConfig

    @classmethod
    def from_env(
        cls, kwargs: dict[str, Any], *, n_agents: int, action_dim: int, adjacency: Any
    ) -> dict[str, Any]:
        """The robot's kinematic adjacency is the graph."""
        return {**kwargs, "adjacency": adjacency}

    def __init__(self, config: PhysicalConfig) -> None:
        adj = torch.as_tensor(np.asarray(config.adjacency, dtype=np.float64)).float()
        adj.fill_diagonal_(0.0)
        reach = (adj > 0).float()
        linked = reach.clone()
        for _ in range(config.hops - 1):  # built once, at construction
            linked = ((linked + linked @ reach) > 0).float()
        w = torch.where(linked > 0, adj.clamp_min(0).where(adj > 0, torch.ones_like(adj)), 0.0)
        w.fill_diagonal_(config.self_weight)
        if config.normalize:
            w = w / w.sum(-1, keepdim=True).clamp_min(1e-12)
        super().__init__(config, w)
