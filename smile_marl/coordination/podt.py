"""PODT: a sparse coordination graph from the prediction of others' dynamics.

Each agent ``i`` has a predictor ``P_i(s_i, a_i) → (ŝ'_1, …, ŝ'_n)`` of every agent's next local
state from its own state and action, trained online by a supervised loss
(:meth:`PODT.predictor_loss`). The DoI ``e_ij`` is agent ``i``'s prediction error on agent
``j`` (``j ≠ i``): a large error means ``i``'s own state and action do not explain ``j``'s
motion, so ``i`` needs to observe ``j``. The coordination graph links each agent to itself and to
its ``top_k`` largest ``e_ij``, and

    ŝ_i = concat_j(w_ij · s_j) ⊕ s_g,   w_ii = 1, w_ij = 0 off the graph     (eq. 1)

with ``w_ij = 1`` on a link (``weighting="binary"``) or ``e_ij / max_l e_il``
(``weighting="doi"``). ``layout="compact"`` keeps only the ``top_k + 1`` linked agents' blocks
(self first, then neighbours by index): ``M = (top_k + 1)·L + G`` instead of ``n·L + G``, for an
O(n·k) forward pass.

**DoI per batch, not per state (a deliberate choice).** A per-state prediction error needs the
true next state, i.e. the future, at decision time. PODT therefore keeps a *running estimate*:
:meth:`PODT.update_doi` folds each collected batch's mean errors (per target dimension normalised
by its batch standard deviation) into an exponential moving average, and the graph is recomputed
from that. At decision time the module reads only this estimate, built from transitions already
collected: it is causal. Call ``update_doi`` after the policy update on a batch, so that PPO's
probability ratio uses the graph that collected the batch.

Shapes: ``(joint, observation) [*B, n, L + G] → (joint, enhanced_observation) [*B, n, M]``,
``(joint, doi) [*B, n, n]`` (the weights ``w``). :meth:`predictor_loss` and :meth:`update_doi` read
``(joint, observation)``, ``(joint, action) [*B, n, A]`` and ``("next", joint, observation)``.
"""

from __future__ import annotations

from typing import Any

import torch
from tensordict import TensorDictBase

from smile_marl.coordination.base import CoordinationModule
from smile_marl.coordination.configs import PODTConfig
from smile_marl.coordination.nets import AgentMLP

__all__ = ["PODT", "PODTConfig"]


class PODT(CoordinationModule):
    """PODT coordination; see the module docstring."""

    config_cls = PODTConfig
    graph_kind = "running"

    @classmethod
    def from_env(
        cls, kwargs: dict[str, Any], *, n_agents: int, action_dim: int, adjacency: Any
    ) -> dict[str, Any]:
        """``top_k="auto"`` (the configs' default) becomes ``min(2, n_agents - 1)`` links; the
        predictors take each agent's ``action_dim`` unless it is given."""
        kwargs = dict(kwargs)
        if kwargs.get("top_k") == "auto":
            kwargs["top_k"] = min(2, n_agents - 1)
        kwargs.setdefault("action_dim", action_dim)
        return kwargs

    def after_update(self, td: TensorDictBase) -> None:
        self.update_doi(td)

    def __init__(self, config: PODTConfig) -> None:
        super().__init__(config)
        c = config
        n, L = c.n_agents, c.local_dim
        in_dim = L + c.action_dim + (n if c.share_params else 0)
        self.predictor = AgentMLP(
            in_dim, n * L, hidden=c.hidden, n_agents=None if c.share_params else n
        )
        eye = torch.eye(n, dtype=torch.bool)
        self.register_buffer("off_diagonal", ~eye, persistent=False)
        self.register_buffer("agent_ids", eye.float(), persistent=False)
        # Running estimate of e_ij (uniform until the first update) and the graph built from it.
        self.register_buffer("error_estimate", (~eye).float())
        self.register_buffer("updates", torch.zeros((), dtype=torch.long))
        self.register_buffer("weights", torch.zeros(n, n))
        self.register_buffer("neighbors", torch.zeros(n, c.top_k + 1, dtype=torch.long))
        self._rebuild_graph()

    @property
    def enhanced_dim(self) -> int:
        blocks = self.config.top_k + 1 if self.config.layout == "compact" else self.n_agents
        return blocks * self.local_dim + self.global_dim

    # -- the graph -----------------------------------------------------------------------------
    @torch.no_grad()
    def _rebuild_graph(self) -> None:
        c, n = self.config, self.n_agents
        est = self.error_estimate.masked_fill(~self.off_diagonal, float("-inf"))
        # Ties (e.g. before the first update) go to the lower agent index, deterministically.
        order = torch.argsort(-est, dim=-1, stable=True)[:, : c.top_k]  # [n, k], never self
        w = torch.zeros(n, n, device=est.device)
        if c.top_k > 0:
            if c.weighting == "binary":
                w.scatter_(1, order, 1.0)
            else:
                e = self.error_estimate.gather(1, order)
                w.scatter_(1, order, e / e.max(-1, keepdim=True).values.clamp_min(1e-12))
        w.fill_diagonal_(1.0)
        self.weights.copy_(w)
        nbrs = torch.cat([torch.arange(n, device=est.device)[:, None], order.sort(-1).values], 1)
        self.neighbors.copy_(nbrs)

    def graph(self) -> torch.Tensor:
        """The current weights ``w`` ``[n, n]`` (row ``i``: self and ``top_k`` links)."""
        return self.weights

    def target_graph(self) -> torch.Tensor:
        """``W_p``: the graph with rows normalised to sum to 1 (A-PODT's attention target)."""
        return self.weights / self.weights.sum(-1, keepdim=True)

    def coordinate(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        s, g = self.split(obs)
        w = self.weights.to(obs.dtype)
        doi = w.expand(*obs.shape[:-2], self.n_agents, self.n_agents)
        if self.config.layout == "dense":
            return self.weighted_states(s, g, w), doi
        nbrs = self.neighbors  # [n, k+1]
        picked = s[..., nbrs, :]  # [*B, n, k+1, L]
        coef = w.gather(1, nbrs)[..., None]  # [n, k+1, 1]
        return torch.cat([(coef * picked).flatten(-2), g], dim=-1), doi

    # -- the predictor ------------------------------------------------------------------------
    def predictor_parameters(self) -> list[torch.nn.Parameter]:
        return list(self.predictor.parameters())

    def _errors(self, td: TensorDictBase) -> torch.Tensor:
        """Normalised squared prediction errors ``[*B, n(i), n(j)]`` (diagonal included)."""
        gk = self.config.group
        obs, nxt = td.get((gk, "observation")), td.get(("next", gk, "observation"))
        action = td.get((gk, "action"))
        self.check_observation(obs)
        self.check_observation(nxt)
        if action.shape[-2:] != (self.n_agents, self.config.action_dim):
            raise ValueError(
                f"{(gk, 'action')}: expected [*B, {self.n_agents}, {self.config.action_dim}], "
                f"got {tuple(action.shape)}"
            )
        L = self.local_dim
        s, target = obs[..., :L], nxt[..., :L]
        x = torch.cat([s, action.to(s.dtype)], dim=-1)
        if self.config.share_params:
            x = torch.cat([x, self.agent_ids.to(s.dtype).expand(*s.shape[:-1], -1)], dim=-1)
        pred = self.predictor(x.unsqueeze(-2)).squeeze(-2)  # [*B, n, n·L]
        pred = pred.unflatten(-1, (self.n_agents, L))  # [*B, n(i), n(j), L]
        flat_target = target.reshape(-1, self.n_agents, L)
        scale = flat_target.std(0, unbiased=False).clamp_min(1e-3).detach()  # per (j, dim)
        diff = (pred - target.unsqueeze(-3)) / scale
        return diff.square().mean(-1)

    def predictor_loss(self, td: TensorDictBase) -> torch.Tensor:
        """The predictors' supervised loss (mean normalised squared error over ``j ≠ i``)."""
        err = self._errors(td)
        return err[..., self.off_diagonal].mean()

    @torch.no_grad()
    def update_doi(self, td: TensorDictBase) -> torch.Tensor:
        """Fold this batch's mean errors into the running DoI estimate and rebuild the graph.

        Returns the batch's error matrix ``[n, n]`` (diagonal zero).
        """
        err = self._errors(td).reshape(-1, self.n_agents, self.n_agents).mean(0)
        err = err.masked_fill(~self.off_diagonal, 0.0)
        if int(self.updates) == 0:
            self.error_estimate.copy_(err)
        else:
            self.error_estimate.lerp_(err, self.config.ema)
        self.updates += 1
        self._rebuild_graph()
        return err

    def _load_from_state_dict(self, *args: Any, **kwargs: Any) -> None:
        super()._load_from_state_dict(*args, **kwargs)
        self._rebuild_graph()
