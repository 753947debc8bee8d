"""Multi-agent PPO on joint agents: the policy, the critic and TorchRL's PPO loss.

Data flow (keys under the ``"joint"`` group; ``n`` agents, batch ``*B``)::

    (joint, observation) [*B, n, L+G] ─ coordination ─► (joint, enhanced_observation) [*B, n, M]
                                                      └► (joint, doi) [*B, n, n]
    enhanced ─ actor MLP (per agent) ─► (joint, loc) ─┬─ IndependentNormal ─► (joint, action)
                    state-independent log std ─► (joint, scale)
    critic "decentralized": enhanced ─ value MLP (per agent) ─► (joint, state_value) [*B, n, 1]
    critic "centralized":   state ─ value MLP ─► (joint, state_value), one value for all agents

The loss is TorchRL's :class:`~torchrl.objectives.multiagent.IPPOLoss` (decentralized critic) or
:class:`~torchrl.objectives.multiagent.MAPPOLoss` (centralized), keys remapped with ``set_keys``,
GAE with the team reward per agent; ``algo.loss=a2c`` or ``reinforce`` (the paper's baselines)
swaps in TorchRL's :class:`~torchrl.objectives.A2CLoss` or
:class:`~torchrl.objectives.ReinforceLoss` on the same modules. The actor and the critic share
one coordination module.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch
from tensordict.nn import TensorDictModule, TensorDictModuleBase, TensorDictSequential
from torch import nn
from torchrl.modules import ProbabilisticActor
from torchrl.modules.distributions import IndependentNormal
from torchrl.objectives import A2CLoss, ReinforceLoss, ValueEstimators
from torchrl.objectives.multiagent import IPPOLoss, MAPPOLoss

from smile_marl import coordination
from smile_marl.algos.settings import TrainSettings
from smile_marl.coordination.nets import AgentMLP

__all__ = ["PPOModules", "a2c_loss", "build_ppo", "ppo_loss", "reinforce_loss"]

_ACTIVATIONS = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU}


class AgentHead(nn.Module):
    """``[*B, n, M] → [*B, n, out]`` with per-agent (or shared + one-hot id) parameters."""

    def __init__(self, in_dim: int, out_dim: int, n_agents: int, s: TrainSettings) -> None:
        super().__init__()
        self.share = s.share_params
        self.n_agents = n_agents
        extra = n_agents if self.share else 0
        self.mlp = AgentMLP(
            in_dim + extra,
            out_dim,
            hidden=s.hidden,
            n_agents=None if self.share else n_agents,
            activation=_ACTIVATIONS[s.activation],
        )
        self.register_buffer("ids", torch.eye(n_agents), persistent=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.share:
            x = torch.cat([x, self.ids.to(x.dtype).expand(*x.shape[:-1], self.n_agents)], -1)
        return self.mlp(x.unsqueeze(-2)).squeeze(-2)


class LocScale(nn.Module):
    """Gaussian parameters: the head's mean and a learned, state-independent std per agent.

    ``pad_mask`` (``[n, A]`` bool, a partition's padding action entries, which the env ignores):
    those entries get mean 0 and std 1, fixed, so that their log-probabilities are the same
    under every policy (PPO's ratio and the entropy see only the real entries) and their
    parameters get no gradient."""

    def __init__(
        self,
        head: AgentHead,
        n_agents: int,
        action_dim: int,
        init_log_std: float,
        pad_mask: torch.Tensor | None = None,
    ) -> None:
        super().__init__()
        self.head = head
        self.log_std = nn.Parameter(torch.full((n_agents, action_dim), float(init_log_std)))
        self.real: torch.Tensor | None
        if pad_mask is not None and bool(pad_mask.any()):
            self.register_buffer("real", (~pad_mask.bool()).to(torch.float32))
        else:
            self.real = None

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        loc = self.head(x)
        if self.real is None:
            return loc, self.log_std.exp().expand_as(loc)
        real = self.real.to(loc.dtype)
        return loc * real, (self.log_std * real).exp().expand_as(loc)


class CentralValue(nn.Module):
    """``state [*B, S] → [*B, n, 1]``: one value for the team, given to every agent."""

    def __init__(self, state_dim: int, n_agents: int, s: TrainSettings) -> None:
        super().__init__()
        self.n_agents = n_agents
        self.mlp = AgentMLP(
            state_dim, 1, hidden=s.hidden, n_agents=None, activation=_ACTIVATIONS[s.activation]
        )

    def forward(self, state: torch.Tensor) -> torch.Tensor:
        v = self.mlp(state.unsqueeze(-2).unsqueeze(-2)).squeeze(-2)  # [*B, 1, 1]
        return v.expand(*state.shape[:-1], self.n_agents, 1)


@dataclass
class PPOModules:
    coordination: coordination.CoordinationModule
    policy: ProbabilisticActor
    critic: TensorDictModuleBase
    loss: IPPOLoss | MAPPOLoss | A2CLoss | ReinforceLoss
    head: nn.Module | None = None  # the policy's Gaussian head (enhanced state → loc, scale)


def build_ppo(
    *,
    n_agents: int,
    local_dim: int,
    global_dim: int,
    state_dim: int,
    action_dim: int,
    adjacency: torch.Tensor | None,
    s: TrainSettings,
    group: str = "joint",
    action_pad_mask: torch.Tensor | None = None,
) -> PPOModules:
    """Build the coordination module, the actor, the critic and the PPO loss for ``s``.

    ``group`` is the env's agent group: ``"joint"`` (one agent per joint) or ``"robot"`` (one
    agent for the whole robot, the single-agent baseline, with ``doi=none``).
    ``action_pad_mask``: ``[n, A]``, a partition's padding action entries (see
    :class:`LocScale`).
    """
    G = group
    kwargs = coordination.env_kwargs(
        s.method,
        dict(s.doi_kwargs, group=group),
        n_agents=n_agents,
        action_dim=action_dim,
        adjacency=adjacency,
    )
    coord = coordination.make(
        s.method, n_agents=n_agents, local_dim=local_dim, global_dim=global_dim, **kwargs
    )
    m = coord.enhanced_dim
    actor_net = TensorDictModule(
        LocScale(
            AgentHead(m, action_dim, n_agents, s),
            n_agents,
            action_dim,
            s.init_log_std,
            pad_mask=action_pad_mask,
        ),
        in_keys=[(G, "enhanced_observation")],
        out_keys=[(G, "loc"), (G, "scale")],
    )
    policy = ProbabilisticActor(
        TensorDictSequential(coord, actor_net),
        in_keys={"loc": (G, "loc"), "scale": (G, "scale")},
        out_keys=[(G, "action")],
        distribution_class=IndependentNormal,
        return_log_prob=True,
        log_prob_key=(G, "action_log_prob"),
    )
    if s.critic == "decentralized":
        critic: TensorDictModuleBase = TensorDictSequential(
            coord,
            TensorDictModule(
                AgentHead(m, 1, n_agents, s),
                in_keys=[(G, "enhanced_observation")],
                out_keys=[(G, "state_value")],
            ),
        )
        loss_cls = IPPOLoss
    else:
        critic = TensorDictModule(
            CentralValue(state_dim, n_agents, s), in_keys=["state"], out_keys=[(G, "state_value")]
        )
        loss_cls = MAPPOLoss
    if s.build_loss is None:
        raise ValueError(f"config algo.loss: {s.loss!r} is not a loss of the on-policy loop")
    loss = s.build_loss(policy, critic, loss_cls, s)
    loss.set_keys(
        reward=(G, "reward"),
        action=(G, "action"),
        sample_log_prob=(G, "action_log_prob"),
        value=(G, "state_value"),
        advantage=(G, "advantage"),
        value_target=(G, "value_target"),
        done=(G, "done"),
        terminated=(G, "terminated"),
    )
    loss.make_value_estimator(ValueEstimators.GAE, gamma=s.gamma, lmbda=s.lmbda)
    return PPOModules(
        coordination=coord, policy=policy, critic=critic, loss=loss, head=actor_net.module
    )


# -- the shipped on-policy losses (registered in smile_marl.algos.rules) ----------------------
def ppo_loss(policy: Any, critic: Any, ppo_cls: type, s: TrainSettings) -> Any:
    """PPO's clipped objective: ``IPPOLoss`` (a critic per agent) or ``MAPPOLoss`` (central)."""
    return ppo_cls(
        policy,
        critic,
        clip_epsilon=s.clip_epsilon,
        entropy_coeff=s.entropy_coeff,
        critic_coeff=s.critic_coeff,
        loss_critic_type="l2",
        normalize_advantage=s.normalize_advantage,
    )


def a2c_loss(policy: Any, critic: Any, ppo_cls: type, s: TrainSettings) -> Any:
    """The paper's actor-critic baseline (TorchRL's ``A2CLoss``)."""
    return A2CLoss(
        policy,
        critic,
        entropy_bonus=s.entropy_coeff > 0,
        entropy_coeff=s.entropy_coeff,
        critic_coeff=s.critic_coeff,
        loss_critic_type="l2",
    )


def reinforce_loss(policy: Any, critic: Any, ppo_cls: type, s: TrainSettings) -> Any:
    """REINFORCE with a learned baseline: advantages from GAE with ``lmbda = 1``."""
    return ReinforceLoss(policy, critic, loss_critic_type="l2")
