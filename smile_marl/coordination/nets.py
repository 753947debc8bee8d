"""Small MLPs with shared or per-agent parameters (batched weights, no Python loop over agents).

Inputs are laid out ``[*B, n, K, in]``: the agent dimension ``n`` (whose parameters apply) and an
extra dimension ``K`` (1 for per-agent inputs, ``n`` for pairs ``(i, j)``). With per-agent
parameters, agent ``i``'s weights ``W[i]`` transform every ``x[..., i, k, :]`` in one ``einsum``.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import torch
from torch import nn

__all__ = ["AgentLinear", "AgentMLP"]


class AgentLinear(nn.Module):
    """``y = x W + b`` with ``W`` shared (``n_agents=None``) or one per agent.

    Shapes: ``[*B, n, K, in] → [*B, n, K, out]``.
    """

    def __init__(self, in_features: int, out_features: int, *, n_agents: int | None) -> None:
        super().__init__()
        self.in_features, self.out_features, self.n_agents = in_features, out_features, n_agents
        lead = () if n_agents is None else (n_agents,)
        self.weight = nn.Parameter(torch.empty(*lead, in_features, out_features))
        self.bias = nn.Parameter(torch.empty(*lead, out_features))
        self.reset_parameters()

    def reset_parameters(self) -> None:
        # nn.Linear's default initialisation, independently for each agent.
        bound = 1.0 / math.sqrt(self.in_features) if self.in_features > 0 else 0.0
        nn.init.uniform_(self.weight, -bound, bound)
        nn.init.uniform_(self.bias, -bound, bound)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.n_agents is None:
            return self.forward_agent_major(x)  # shared weights: any layout
        n, k = x.shape[-3], x.shape[-2]
        lead = x.shape[:-3]
        y = self.forward_agent_major(
            x.movedim(-3, 0).reshape(n, math.prod(lead) * k, self.in_features)
        )
        return y.reshape(n, *lead, k, self.out_features).movedim(0, -3)

    def forward_agent_major(self, x: torch.Tensor) -> torch.Tensor:
        """The agent-major layout ``[n, M, in] → [n, M, out]``: per-agent parameters in one
        batched matmul over agents (``baddbmm``, ~1.3-1.5× faster than an ``einsum`` on CPU);
        shared ones in one matmul."""
        if self.n_agents is None:
            return x @ self.weight + self.bias
        return torch.baddbmm(self.bias[:, None, :], x, self.weight)

    def extra_repr(self) -> str:
        return f"in={self.in_features}, out={self.out_features}, n_agents={self.n_agents}"


class AgentMLP(nn.Sequential):
    """An MLP of :class:`AgentLinear` layers: ``[*B, n, K, in] → [*B, n, K, out]``.

    Args:
        in_features, out_features: input and output widths.
        hidden: hidden layer widths.
        n_agents: ``None`` to share parameters across agents, else one set per agent.
        activation: the hidden activation (a module class).
        output_activation: an activation after the last layer, or ``None``.
    """

    def __init__(
        self,
        in_features: int,
        out_features: int,
        *,
        hidden: Sequence[int] = (64,),
        n_agents: int | None,
        activation: type[nn.Module] = nn.Tanh,
        output_activation: type[nn.Module] | None = None,
    ) -> None:
        widths = [in_features, *hidden, out_features]
        layers: list[nn.Module] = []
        for k, (a, b) in enumerate(itertools.pairwise(widths)):
            layers.append(AgentLinear(a, b, n_agents=n_agents))
            if k < len(widths) - 2:
                layers.append(activation())
        if output_activation is not None:
            layers.append(output_activation())
        super().__init__(*layers)
        self.n_agents = n_agents
        self.out_features = out_features

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.n_agents is None:
            return super().forward(x)
        # Per-agent parameters: move to the agent-major layout [n, B·K, in] once, run every
        # layer there (contiguous, so the activations are vectorised: on the [*B, n, K, h]
        # views a layer-by-layer layout change leaves, tanh runs ~3x slower), move back once.
        n, k = x.shape[-3], x.shape[-2]
        lead = x.shape[:-3]
        h = self.forward_agent_major(x.movedim(-3, 0).reshape(n, math.prod(lead) * k, x.shape[-1]))
        return h.reshape(n, *lead, k, self.out_features).movedim(0, -3)

    def forward_agent_major(self, x: torch.Tensor) -> torch.Tensor:
        """The MLP on inputs already in the agent-major layout ``[n, M, in] → [n, M, out]``
        (row block ``i`` is agent ``i``'s), for callers that build their inputs that way."""
        for layer in self:
            x = layer.forward_agent_major(x) if isinstance(layer, AgentLinear) else layer(x)
        return x
