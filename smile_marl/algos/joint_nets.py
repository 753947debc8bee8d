"""The networks of the per-joint off-policy rules (MATD3, MASAC).

Shapes (``n`` agents, ``L + G`` an agent's observation, ``M`` its enhanced observation, ``A``
an agent's action width: 1, or a partition's largest group; ``S`` the robot's state, ``R`` the
real action entries: the robot's controls)::

    state [*B, S] ─ JointObservations ─► (joint, observation) [*B, n, L+G]   (the env's layout)
    (joint, observation) ─ coordination ─► (joint, enhanced_observation) [*B, n, M], (joint, doi)
    enhanced ─ DeterministicJointHead ─► (joint, action) [*B, n, A]     (MATD3)
    enhanced ─ GaussianJointHead ─► loc, scale [*B, n, A] ─ tanh ─► (joint, action)   (MASAC)
    state, joint action ─ CentralQ ─► Q [*B, 1]                          (twin critics)

Each agent's controls are squashed into its actuators' ranges; a partition's padding entries
(which no actuator reads) are 0 and take no part in the critics or the log-probabilities.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from torch import nn

from smile_marl.algos.robot_nets import mlp
from smile_marl.coordination.nets import AgentMLP

__all__ = [
    "CentralQ",
    "DeterministicJointHead",
    "GaussianJointHead",
    "JointActionSpace",
    "JointObservations",
    "MeanAction",
]


class JointObservations(nn.Module):
    """``[*B, S]`` robot states → ``[*B, n, L + G]`` the agents' observations, gathered by the
    env's :class:`~smile_marl.envs.decomposition.ObservationLayout` (``obs_index``; padding 0):
    the same values the joint-view env gives, so the replay buffer keeps only robot states."""

    def __init__(self, layout: Any) -> None:
        super().__init__()
        # a constant, not a buffer: it is the robot's, not a learned or saved state
        self.index = torch.as_tensor(np.asarray(layout.obs_index), dtype=torch.long)
        self.padded = bool(layout.padded)

    def forward(self, state: torch.Tensor) -> torch.Tensor:
        if self.padded:  # index S is the padding's 0
            state = torch.cat([state, state.new_zeros(*state.shape[:-1], 1)], -1)
        return state[..., self.index]


class JointActionSpace:
    """The agents' action ranges: ``low``, ``high``, ``real`` ``[n, A]`` (``real``: 1.0 at the
    entries an actuator reads) and ``real_index`` ``[R]`` (those entries in a flat ``[n·A]``
    action), from a :class:`~smile_marl.envs.batched.BatchedJointsEnv`."""

    def __init__(self, env: Any) -> None:
        p = env.partition
        if p is None:
            low, high = env.ctrl_low[:, None], env.ctrl_high[:, None]
            pad = np.zeros(low.shape, dtype=bool)
        else:
            low, high, pad = p.ctrl_low, p.ctrl_high, p.pad_mask
        self.low = torch.as_tensor(np.where(pad, 0.0, low), dtype=torch.float32)
        self.high = torch.as_tensor(np.where(pad, 0.0, high), dtype=torch.float32)
        self.real = torch.as_tensor(~pad, dtype=torch.float32)
        self.real_index = torch.as_tensor(np.flatnonzero(~pad.reshape(-1)), dtype=torch.long)
        self.n_agents, self.width = int(low.shape[0]), int(low.shape[1])
        self.scale, self.bias = (self.high - self.low) / 2, (self.high + self.low) / 2
        #: the flat ``[n·A]`` bounds of a uniform random action (padding: 0)
        self.flat_low, self.flat_high = self.low.reshape(-1), self.high.reshape(-1)

    @property
    def n_real(self) -> int:
        """``R``, the real entries (the robot's controls)."""
        return int(self.real_index.numel())

    def squash(self, u: torch.Tensor) -> torch.Tensor:
        """``tanh(u)`` into each entry's range; padding 0. ``u``: ``[*B, n, A]``."""
        return torch.tanh(u) * self.scale + self.bias

    def clamp(self, action: torch.Tensor) -> torch.Tensor:
        return torch.maximum(torch.minimum(action, self.high), self.low)

    def flat_real(self, action: torch.Tensor) -> torch.Tensor:
        """``[*B, n, A]`` → ``[*B, R]``: the entries an actuator reads."""
        return action.flatten(-2)[..., self.real_index]


class _AgentNet(nn.Module):
    """``[*B, n, M] → [*B, n, out]``: one MLP per agent, or one shared with a one-hot id."""

    def __init__(
        self, in_dim: int, out_dim: int, n_agents: int, hidden: Sequence[int], share: bool
    ) -> None:
        super().__init__()
        self.share, self.n_agents = share, n_agents
        self.mlp = AgentMLP(
            in_dim + (n_agents if share else 0),
            out_dim,
            hidden=tuple(hidden),
            n_agents=None if share else n_agents,
            activation=nn.ReLU,
        )
        self.ids = torch.eye(n_agents)  # a constant (TorchRL-free; not saved)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.share:
            x = torch.cat([x, self.ids.to(x.dtype).expand(*x.shape[:-1], self.n_agents)], -1)
        return self.mlp(x.unsqueeze(-2)).squeeze(-2)


class DeterministicJointHead(nn.Module):
    """MATD3's actors: ``enhanced [*B, n, M]`` → ``tanh(MLP_i(ŝ_i))`` in agent ``i``'s
    ranges, ``[*B, n, A]`` (padding 0)."""

    def __init__(
        self, in_dim: int, space: JointActionSpace, hidden: Sequence[int], *, share: bool
    ) -> None:
        super().__init__()
        self.space = space
        self.net = _AgentNet(in_dim, space.width, space.n_agents, hidden, share)

    def forward(self, enhanced: torch.Tensor) -> torch.Tensor:
        return self.space.squash(self.net(enhanced))


class GaussianJointHead(nn.Module):
    """MASAC's actors: ``enhanced [*B, n, M]`` → the Gaussian before the tanh, ``loc, scale``
    ``[*B, n, A]`` (the std through TorchRL's ``NormalParamExtractor``, as the robot-level SAC's
    :class:`~smile_marl.algos.robot_nets.GaussianHead`)."""

    def __init__(
        self, in_dim: int, space: JointActionSpace, hidden: Sequence[int], *, share: bool
    ) -> None:
        from tensordict.nn import NormalParamExtractor

        super().__init__()
        self.space = space
        self.net = _AgentNet(in_dim, 2 * space.width, space.n_agents, hidden, share)
        self.split = NormalParamExtractor(scale_mapping="biased_softplus_1.0", scale_lb=0.1)

    def forward(self, enhanced: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.split(self.net(enhanced))

    def sample(self, enhanced: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """A reparameterised action ``[*B, n, A]`` and the joint policy's log-probability
        ``[*B, 1]`` (the sum over the agents' real entries; the tanh's change of variables as
        CleanRL's ``sac_continuous_action``). Draws from torch's global generator."""
        loc, scale = self(enhanced)
        u = loc + scale * torch.randn_like(loc)
        y = torch.tanh(u)
        s = self.space
        log_prob = torch.distributions.Normal(loc, scale).log_prob(u)
        log_prob = log_prob - torch.log(s.scale * (1 - y.square()) + 1e-6)
        log_prob = (log_prob * s.real).flatten(-2).sum(-1, keepdim=True)
        return y * s.scale + s.bias, log_prob

    def mean_action(self, enhanced: torch.Tensor) -> torch.Tensor:
        """The deterministic action: ``tanh(loc)`` in the ranges."""
        loc, _ = self(enhanced)
        return self.space.squash(loc)


class MeanAction(nn.Module):
    """A :class:`GaussianJointHead`'s deterministic action as a module (the acting policy that
    ``smile-explain`` reads)."""

    def __init__(self, head: GaussianJointHead) -> None:
        super().__init__()
        self.head = head

    def forward(self, enhanced: torch.Tensor) -> torch.Tensor:
        return self.head.mean_action(enhanced)


class CentralQ(nn.Module):
    """A centralised critic: ``Q(s, a)`` of the robot's state ``[*B, S]`` and the joint action
    ``[*B, n, A]`` (its real entries), ``[*B, 1]``: CleanRL's critic on the whole robot."""

    def __init__(self, state_dim: int, space: JointActionSpace, hidden: Sequence[int]) -> None:
        super().__init__()
        self.space = space
        self.net = mlp(state_dim + space.n_real, 1, hidden)

    def forward(self, state: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([state, self.space.flat_real(action)], -1))
