"""The networks of the whole-robot off-policy rules (DDPG, TD3, SAC): CleanRL's MuJoCo shapes.

``[..., S]`` robot states, ``[..., A]`` controls in ``[low, high]`` (per control). Each is a
plain ``nn.Module`` wrapped by the rule in a ``TensorDictModule`` for TorchRL's loss.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

__all__ = ["GaussianHead", "QCritic", "SquashedActor", "mlp"]


def mlp(in_dim: int, out_dim: int, hidden: Sequence[int]) -> nn.Sequential:
    """``Linear → ReLU`` per hidden width, then a linear output."""
    layers: list[nn.Module] = []
    for h in hidden:
        layers += [nn.Linear(in_dim, h), nn.ReLU()]
        in_dim = h
    layers.append(nn.Linear(in_dim, out_dim))
    return nn.Sequential(*layers)


class SquashedActor(nn.Module):
    """The deterministic actor: ``tanh(MLP(s)) · (high − low)/2 + (high + low)/2``."""

    def __init__(
        self, S: int, A: int, low: torch.Tensor, high: torch.Tensor, hidden: Sequence[int]
    ) -> None:
        super().__init__()
        self.net = mlp(S, A, hidden)
        # constants, not buffers: TorchRL's losses take every buffer for a target parameter
        self.scale, self.bias = (high - low) / 2, (high + low) / 2

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.net(obs)) * self.scale + self.bias


class QCritic(nn.Module):
    """``Q(s, a)``: an MLP of the concatenated state and action, ``[..., 1]``."""

    def __init__(self, S: int, A: int, hidden: Sequence[int]) -> None:
        super().__init__()
        self.net = mlp(S + A, 1, hidden)

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([obs, action], -1))


class GaussianHead(nn.Module):
    """SAC's actor body: an MLP of the state to the mean and the std of a Gaussian before the
    tanh (``loc, scale``, each ``[..., A]``; the std through TorchRL's ``NormalParamExtractor``,
    a softplus biased to 1 at 0 and bounded below by 0.1, the settings of TorchRL's SAC
    example)."""

    def __init__(self, S: int, A: int, hidden: Sequence[int]) -> None:
        from tensordict.nn import NormalParamExtractor

        super().__init__()
        self.net = mlp(S, 2 * A, hidden)
        self.split = NormalParamExtractor(scale_mapping="biased_softplus_1.0", scale_lb=0.1)

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.split(self.net(obs))
