"""HAPPO (Kuba et al., 2022; HARL's ``happo``): heterogeneous-agent PPO on the on-policy path.

Collection, reward scaling, GAE with the centralised critic ``V(s)`` and the DoI predictors'
epoch are the on-policy loop's (:mod:`smile_marl.algos.on_policy`); the update differs. Each
iteration:

1. the critic: ``epochs`` epochs of minibatches of TorchRL's ``MAPPOLoss.loss_critic`` (its own
   Adam);
2. the agents, in a random order ``i_1 … i_n`` drawn each iteration (the run's permutation
   generator): agent ``i_m`` makes ``epochs`` epochs of minibatches on the clipped objective
   weighted by ``M`` (HARL's ``factor``)::

       L_m = −mean( M · min(r_m·Â, clip(r_m, 1 ± ε)·Â) ) − c_H · H(π_{i_m})
       M   = Π_{k<m} π_{i_k}^{new}(a_{i_k}|ŝ_{i_k}) / π_{i_k}^{old}(a_{i_k}|ŝ_{i_k})   (detached)

   ``Â`` the team's advantage, normalised once over the batch (HARL's choice; PPO's loss
   normalises per minibatch), ``r_m`` agent ``i_m``'s own ratio. After agent ``i_m``'s epochs
   ``M`` is recomputed on the whole batch as the joint ratio of the agents updated so far under
   the current parameters (:meth:`HAPPOUpdate.joint_ratio`). Without a shared module between
   the agents (``doi=none``, ``physical``, ``full``, PODT: per-agent heads) this equals HARL's
   running product, since an agent's update leaves the others' policies as they were; with a
   learned graph, whose parameters every agent's policy shares, it also counts what the later
   agents' steps did to the earlier agents' policies through the graph.

Every agent has its own Adam (HARL's per-agent optimisers). Its heads are slices of the
per-agent tensors (:class:`~smile_marl.coordination.nets.AgentLinear`), so agent ``i``'s Adam
holds all of the policy's parameters but only ever receives gradients in its slice (and in the
shared coordination module's): its moments are zero elsewhere and it moves nothing else. The
shared coordination module is stepped by each agent's optimiser on that agent's loss, inside the
coordination hooks (``minibatch_pass``, ``auxiliary_loss``, ``after_backward``: A-PODT's eq. 5),
whatever the ``doi=`` method. HAPPO needs heterogeneous agents (``algo.model.share_params=false``)
and the centralised critic (``algo.model.critic=centralized``).
"""

from __future__ import annotations

from typing import Any

import torch

__all__ = ["HAPPOUpdate", "happo_surrogate"]


def happo_surrogate(
    ratio: torch.Tensor, advantage: torch.Tensor, factor: torch.Tensor, clip: float
) -> torch.Tensor:
    """``−mean(M · min(r·Â, clip(r, 1 − ε, 1 + ε)·Â))``, all ``[B]``."""
    surr = torch.minimum(ratio * advantage, ratio.clamp(1.0 - clip, 1.0 + clip) * advantage)
    return -(factor * surr).mean()


class HAPPOUpdate:
    """HAPPO's update of one iteration (see the module docstring), with its optimisers as
    checkpoint components (``critic_optim``, ``agent_optims``).

    Args:
        loss: the run's ``MAPPOLoss`` (its critic loss and its actor's log-probabilities).
        coord: the coordination module the actors share.
        actor_params, critic_params: the policy's parameters (the predictors' excluded) and
            the critic's.
        s: the run's :class:`~smile_marl.algos.settings.OnPolicySettings`.
        generator: the permutation generator (the agents' order, the minibatches).
        head: the policy's :class:`~smile_marl.algos.ppo.LocScale` head: an agent's
            minibatch step then runs the coordination module and that agent's head only
            (:meth:`agent_log_prob`), not every agent's; None: the whole policy each step.
    """

    def __init__(
        self,
        *,
        loss: Any,
        coord: Any,
        actor_params: list[Any],
        critic_params: list[Any],
        s: Any,
        generator: Any,
        head: Any = None,
    ) -> None:
        self.loss, self.coord, self.s, self.generator = loss, coord, s, generator
        # the policy's Gaussian head, where one agent's part can run alone (agent_log_prob)
        self.head = head if _per_agent_head(head) else None
        self.actor_params, self.critic_params = actor_params, critic_params
        self.n = coord.n_agents
        self.group = coord.config.group  # "joint", or "agent" with a partition
        self.critic_optim = torch.optim.Adam(critic_params, lr=s.lr, eps=1e-5, fused=True)
        self.agent_optims = [
            torch.optim.Adam(actor_params, lr=s.lr, eps=1e-5, fused=True) for _ in range(self.n)
        ]
        #: the order and the factors ``M`` ``[N]`` of the last iteration, for inspection
        self.last_order: list[int] = []
        self.last_factors: list[torch.Tensor] = []

    @property
    def optimizers(self) -> list[Any]:
        """Every optimiser (the learning rate's annealing sets each)."""
        return [self.critic_optim, *self.agent_optims]

    @property
    def components(self) -> dict[str, Any]:
        return {"critic_optim": self.critic_optim, "agent_optims": _Optims(self.agent_optims)}

    # -- pieces ----------------------------------------------------------------------------
    def log_probs(self, data: Any) -> torch.Tensor:
        """The current policy's log-probabilities ``[N, n]`` of the batch's actions."""
        out = []
        with torch.no_grad():
            for idx in torch.arange(data.shape[0]).split(4096):
                lp, _, _ = self.loss._get_cur_log_prob(data[idx])  # TorchRL's actor hook
                out.append(lp)
        return torch.cat(out)

    def agent_log_prob(self, mb: Any, agent: int) -> tuple[torch.Tensor, torch.Tensor]:
        """Agent ``agent``'s log-probabilities of the batch's actions and its entropies, ``[B]``
        each: the coordination module on every agent (it is shared), then only this agent's
        slice of the per-agent head (HARL runs one agent's actor per step); equal to the whole
        policy's (up to float rounding, an ``addmm`` for a ``baddbmm``)."""
        from smile_marl.coordination.nets import AgentLinear

        head = self.head
        td = self.coord(mb.select((self.group, "observation")))
        x = td.get((self.group, "enhanced_observation"))[:, agent]
        for layer in head.head.mlp:
            if isinstance(layer, AgentLinear):
                x = torch.addmm(layer.bias[agent], x, layer.weight[agent])
            else:
                x = layer(x)
        log_std = head.log_std[agent]
        if head.real is not None:  # a partition's padding: mean 0, std 1 (LocScale)
            real = head.real[agent].to(x.dtype)
            x, log_std = x * real, log_std * real
        normal = torch.distributions.Normal(x, log_std.exp().expand_as(x))
        action = mb.get((self.group, "action"))[:, agent]
        return normal.log_prob(action).sum(-1), normal.entropy().sum(-1)

    def joint_ratio(self, data: Any, agents: list[int]) -> torch.Tensor:
        """``Π_k π_k(a_k)/π_k^{old}(a_k)`` over ``agents`` under the current parameters, ``[N]``."""
        diff = self.log_probs(data) - data.get((self.group, "action_log_prob"))
        return diff[:, agents].sum(-1).exp()

    def update_agent(
        self, data: Any, agent: int, factor: torch.Tensor, advantage: torch.Tensor
    ) -> dict[str, list[float]]:
        """Agent ``agent``'s ``epochs`` epochs of minibatches (its own optimiser)."""
        s, coord = self.s, self.coord
        optim = self.agent_optims[agent]
        stats: dict[str, list[float]] = {"obj": [], "ent": [], "kl": [], "clip": [], "al": []}
        for _ in range(s.epochs):
            for idx in torch.randperm(data.shape[0], generator=self.generator).split(
                s.minibatch_size
            ):
                mb = data[idx]
                with coord.minibatch_pass():
                    if self.head is not None:
                        lp, ent = self.agent_log_prob(mb, agent)
                    else:
                        lp_all, dist, _ = self.loss._get_cur_log_prob(mb)
                        lp, ent = lp_all[:, agent], dist.entropy()[:, agent]
                log_ratio = lp - mb.get((self.group, "action_log_prob"))[:, agent]
                ratio = log_ratio.exp()
                obj = happo_surrogate(ratio, advantage[idx], factor[idx], s.clip_epsilon)
                entropy = ent.mean()
                total = obj - s.entropy_coeff * entropy
                extra = coord.auxiliary_loss(mb)
                if extra is not None:
                    total = total + extra
                optim.zero_grad()
                total.backward()
                aligned = coord.after_backward(mb)
                if aligned is not None:
                    stats["al"].append(aligned)
                torch.nn.utils.clip_grad_norm_(self.actor_params, s.max_grad_norm)
                optim.step()
                with torch.no_grad():
                    stats["obj"].append(float(obj))
                    stats["ent"].append(float(entropy))
                    stats["kl"].append(float(((ratio - 1) - log_ratio).mean()))
                    clipped = (ratio - 1).abs() > s.clip_epsilon
                    stats["clip"].append(float(clipped.float().mean()))
        return stats

    def update_critic(self, data: Any) -> list[float]:
        s, out = self.s, []
        for _ in range(s.epochs):
            for idx in torch.randperm(data.shape[0], generator=self.generator).split(
                s.minibatch_size
            ):
                value_loss = self.loss.loss_critic(data[idx])[0].mean()
                self.critic_optim.zero_grad()
                value_loss.backward()
                torch.nn.utils.clip_grad_norm_(self.critic_params, s.max_grad_norm)
                self.critic_optim.step()
                out.append(float(value_loss.detach()))
        return out

    # -- the iteration -----------------------------------------------------------------------
    def __call__(self, data: Any) -> dict[str, list[float]]:
        """One iteration's update on ``data`` (a flat batch with GAE's advantages and value
        targets); per-minibatch statistics as
        :func:`~smile_marl.algos.on_policy.minibatch_update`'s."""
        stats: dict[str, list[float]] = {k: [] for k in ("obj", "crit", "ent", "kl", "clip", "al")}
        stats["crit"] = self.update_critic(data)
        advantage = data.get((self.group, "advantage"))[
            :, 0, 0
        ]  # the team's (the same for every agent)
        if self.s.normalize_advantage:
            advantage = (advantage - advantage.mean()) / (advantage.std() + 1e-8)
        order = torch.randperm(self.n, generator=self.generator).tolist()
        factor = torch.ones(data.shape[0])
        self.last_order, self.last_factors = order, []
        for m, agent in enumerate(order):
            self.last_factors.append(factor)
            for key, values in self.update_agent(data, agent, factor, advantage).items():
                stats[key] += values
            if m + 1 < len(order):
                factor = self.joint_ratio(data, order[: m + 1])
        return stats


class _Optims:
    """A list of optimisers as one checkpoint component."""

    def __init__(self, optims: list[Any]) -> None:
        self.optims = optims

    def state_dict(self) -> dict[str, Any]:
        return {str(k): o.state_dict() for k, o in enumerate(self.optims)}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if sorted(state) != [str(k) for k in range(len(self.optims))]:
            raise ValueError(
                f"agent_optims: {len(state)} optimiser states, expected {len(self.optims)}"
            )
        for k, o in enumerate(self.optims):
            o.load_state_dict(state[str(k)])


def _per_agent_head(head: Any) -> bool:
    """``head`` is a :class:`~smile_marl.algos.ppo.LocScale` over per-agent layers (no shared
    parameters), so that one agent's part runs alone."""
    from smile_marl.algos.ppo import AgentHead, LocScale
    from smile_marl.coordination.nets import AgentLinear

    if not isinstance(head, LocScale) or not isinstance(head.head, AgentHead) or head.head.share:
        return False
    return all(
        layer.n_agents is not None for layer in head.head.mlp if isinstance(layer, AgentLinear)
    )
