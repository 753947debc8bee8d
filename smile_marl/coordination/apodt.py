"""A-PODT (SMILE eq. 4–5): attention, with its gradient corrected toward the PODT graph.

The enhanced state and the DoI are ATTENTION's (eq. 2–3): ``W_a = Att``. A PODT module keeps the
running graph ``W_p`` (its rows normalised to sum to 1, the target). The alignment loss is

    loss_{a→p} = ‖W_a − W_p‖₂                                            (eq. 4)

(the Frobenius norm per sample, averaged over the batch), and the attention parameters θ receive

    g_θ = (1 − τ) · ∂loss_policy/∂θ + τ · ∂loss_{a→p}/∂θ                  (eq. 5)

while every other parameter (the policy and value heads, the PODT predictors) keeps its plain
gradient. :meth:`APODT.mix_gradients` performs eq. 5 exactly: call it after
``loss_policy.backward()`` and before the optimiser step, with the same observations.

**The target** ``W_p`` (``target=``):

* ``"running"``: PODT's running graph, the same for every sample (rows normalised to sum to 1).
  With binary PODT weights this is uniform over each agent's links, and the attention is pulled
  toward a fixed graph.
* ``"transition"``: PODT's DoI *of this transition*: agent ``i``'s predictors' errors on every
  agent ``j`` for the sampled ``(s, a, s')``, over the attention's support. Row ``i`` keeps an even
  share ``1/|S_i|`` on ``i`` itself and splits the rest over ``j ∈ S_i, j ≠ i`` in proportion to
  ``e_ij``. The attention, which sees only ``s``, then learns to anticipate whose motion agent
  ``i`` cannot predict in this state: a state-dependent graph, still causal at decision time (the
  next state is used only in training, as in PODT's own loss). Needs the TensorDict with
  ``(group, "action")`` and ``("next", group, "observation")``.

Shapes as ATTENTION: ``(joint, observation) [*B, n, L + G] → (joint, enhanced_observation)
[*B, n, n·m + G]``, ``(joint, doi) [*B, n, n]``.

Example:
    >>> import torch
    >>> from smile_marl import coordination
    >>> m = coordination.make("apodt", n_agents=4, local_dim=2, global_dim=3, tau=0.3)
    >>> obs = torch.randn(16, 4, 5)
    >>> head = torch.nn.Linear(m.enhanced_dim, 1)
    >>> loss_policy = head(m.coordinate(obs)[0]).pow(2).mean()
    >>> loss_policy.backward()
    >>> float(m.mix_gradients(obs)) >= 0.0
    True
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

import torch
from tensordict import TensorDictBase

from smile_marl.coordination.attention import Attention
from smile_marl.coordination.base import CoordinationModule
from smile_marl.coordination.configs import APODTConfig
from smile_marl.coordination.podt import PODT

__all__ = ["APODT", "APODTConfig"]


class APODT(CoordinationModule):
    """A-PODT coordination; see the module docstring."""

    config_cls = APODTConfig

    def __init__(self, config: APODTConfig) -> None:
        super().__init__(config)
        self.attention = Attention(config.attention_config())
        self.podt = PODT(config.podt_config())
        self.tau = float(config.tau)

    @property
    def enhanced_dim(self) -> int:
        return self.attention.enhanced_dim

    def attention_parameters(self) -> list[torch.nn.Parameter]:
        return list(self.attention.parameters())

    def predictor_parameters(self) -> list[torch.nn.Parameter]:
        return self.podt.predictor_parameters()

    def coordinate(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        if self.config.support == "podt":
            out = self.attention.coordinate_on(obs, self.podt.neighbors)
        else:
            out = self.attention.coordinate(obs)
        captured = self.__dict__.get("_captured")
        if captured is not None and not captured and out[1].requires_grad:
            captured.append(out[1])
        return out

    @contextlib.contextmanager
    def capture_attention(self) -> Iterator[list[torch.Tensor]]:
        """Within the block, the first ``W_a`` computed with gradients is appended to the
        yielded list: the policy loss's own attention, for :meth:`single_pass_alignment`."""
        self.__dict__["_captured"] = captured = []
        try:
            yield captured
        finally:
            self.__dict__["_captured"] = None

    def alignment_target(self, td: TensorDictBase | None = None) -> torch.Tensor:
        """``W_p`` as configured: per transition of ``td`` or PODT's running graph."""
        if self.config.target == "transition":
            if td is None:
                raise ValueError("target='transition' needs the transitions' TensorDict")
            return self.transition_target(td)
        return self.podt.target_graph()

    def single_pass_alignment(self, w_a: torch.Tensor, td: TensorDictBase) -> torch.Tensor:
        """Eq. 5 in one backward pass with the policy loss: returns ``loss_{a→p}``; add
        ``c · loss_{a→p}`` (``c =`` :attr:`single_pass_coefficient` ``= τ / (1 − τ)``) to the
        policy loss before ``backward()``; then :meth:`finish_single_pass` scales the attention
        gradients by ``1 − τ``. Together:
        ``(1 − τ)·∂L_policy/∂θ + τ·∂loss_{a→p}/∂θ`` for attention parameters (eq. 5), plain
        gradients elsewhere (``loss_{a→p}`` depends only on attention parameters), and one
        attention pass fewer than :meth:`mix_gradients`. ``w_a``: the policy loss's own
        attention (:meth:`capture_attention`). Needs ``τ < 1``."""
        if self.tau >= 1.0 or self.config.scale != "raw":
            raise ValueError(
                "single_pass_alignment needs tau < 1 and scale='raw'; use mix_gradients"
            )
        return self.alignment_loss(w_a, self.alignment_target(td))

    @property
    def single_pass_coefficient(self) -> float:
        return self.tau / (1.0 - self.tau)

    def finish_single_pass(self) -> None:
        for p in self.attention_parameters():
            if p.grad is not None:
                p.grad.mul_(1.0 - self.tau)

    # -- eq. 4 ---------------------------------------------------------------------------------
    def alignment_loss(self, w_a: torch.Tensor, w_p: torch.Tensor | None = None) -> torch.Tensor:
        """``mean_B ‖W_a − W_p‖₂`` for attention graphs ``w_a`` ``[*B, n, n]``; ``w_p``: the
        target (``[n, n]`` or ``[*B, n, n]``; default: PODT's running graph)."""
        if w_p is None:
            w_p = self.podt.target_graph()
        w_p = w_p.to(w_a.dtype).detach()
        diff = (w_a - w_p).flatten(-2)
        return torch.sqrt(diff.square().sum(-1) + 1e-12).mean()

    @torch.no_grad()
    def transition_target(self, td: TensorDictBase) -> torch.Tensor:
        """``W_p`` per transition (``target="transition"``): ``[*B, n, n]``, rows sum to 1."""
        err = self.podt._errors(td)
        n = self.n_agents
        if self.config.support == "podt":
            support = torch.zeros(n, n, dtype=torch.bool, device=err.device)
            support.scatter_(1, self.podt.neighbors.to(err.device), True)
        else:
            support = torch.ones(n, n, dtype=torch.bool, device=err.device)
        others = support & self.podt.off_diagonal.to(err.device)
        e = err.masked_fill(~others, 0.0)
        own = 1.0 / support.sum(-1).to(err.dtype)  # [n]
        rest = e / e.sum(-1, keepdim=True).clamp_min(1e-12) * (1.0 - own)[:, None]
        return rest + torch.diag(own)

    # -- eq. 5 ---------------------------------------------------------------------------------
    def mix_gradients(
        self, obs: torch.Tensor | TensorDictBase, tau: float | None = None
    ) -> torch.Tensor:
        """Replace each attention parameter's ``.grad`` (the policy gradient, from a backward
        already run) by ``(1 − τ)·grad + τ·∂loss_{a→p}/∂θ`` on these observations.

        Args:
            obs: the observations ``[*B, n, L + G]`` the policy loss was computed on, or a
                TensorDict holding them at ``(group, "observation")``.
            tau: overrides the configured τ.

        Returns:
            The alignment loss (detached), for logging.
        """
        tau = self.tau if tau is None else float(tau)
        if self.config.target == "transition" and not isinstance(obs, TensorDictBase):
            g = self.config.group
            raise ValueError(
                "mix_gradients with target='transition' needs the TensorDict of the "
                f"transitions ({(g, 'observation')}, {(g, 'action')}, "
                f"{('next', g, 'observation')})"
            )
        w_p = self.alignment_target(obs if isinstance(obs, TensorDictBase) else None)
        if isinstance(obs, TensorDictBase):
            obs = obs.get(self.in_keys[0])
        self.check_observation(obs)
        params = [p for p in self.attention_parameters() if p.requires_grad]
        with torch.enable_grad():
            _, w_a = self.coordinate(obs)
            loss = self.alignment_loss(w_a, w_p)
            grads = torch.autograd.grad(loss, params, allow_unused=True)
        grads = [torch.zeros_like(p) if g is None else g for p, g in zip(params, grads)]
        if self.config.scale == "matched":  # the alignment gradient at the policy's norm
            policy = [p.grad for p in params if p.grad is not None]
            n_pol = torch.sqrt(sum((g.square().sum() for g in policy), torch.zeros(())))
            n_al = torch.sqrt(sum((g.square().sum() for g in grads), torch.zeros(())))
            grads = [g * (n_pol / n_al.clamp_min(1e-12)) for g in grads]
        for p, g in zip(params, grads):
            p.grad = g.mul(tau) if p.grad is None else p.grad.mul(1.0 - tau).add_(g, alpha=tau)
        return loss.detach()

    # -- the PODT graph, delegated ----------------------------------------------------------------
    def predictor_loss(self, td: TensorDictBase) -> torch.Tensor:
        return self.podt.predictor_loss(td)

    def update_doi(self, td: TensorDictBase) -> torch.Tensor:
        return self.podt.update_doi(td)

    # -- training hooks: eq. 5 in the policy update ---------------------------------------------
    @classmethod
    def from_env(
        cls, kwargs: dict[str, Any], *, n_agents: int, action_dim: int, adjacency: Any
    ) -> dict[str, Any]:
        return PODT.from_env(kwargs, n_agents=n_agents, action_dim=action_dim, adjacency=adjacency)

    @contextlib.contextmanager
    def minibatch_pass(self) -> Iterator[None]:
        """The policy loss in :meth:`shared_forward`; where eq. 5 can run in the same backward
        pass (τ < 1, ``scale="raw"``), its attention is captured for :meth:`auxiliary_loss`."""
        single = self.tau < 1.0 and self.config.scale == "raw"
        capture = self.capture_attention() if single else contextlib.nullcontext()
        self.__dict__["_pass"] = None
        with self.shared_forward(), capture as cap:
            yield
        if single and cap:
            self.__dict__["_pass"] = {"w_a": cap[0]}

    def auxiliary_loss(self, td: TensorDictBase) -> torch.Tensor | None:
        """``c · loss_{a→p}`` of :meth:`single_pass_alignment` when the pass was captured."""
        state = self.__dict__.get("_pass")
        if state is None:
            return None
        state["align"] = self.single_pass_alignment(state["w_a"], td)
        return self.single_pass_coefficient * state["align"]

    def after_backward(self, td: TensorDictBase) -> float | None:
        """Eq. 5: :meth:`finish_single_pass` after a captured pass, else :meth:`mix_gradients`;
        returns the alignment loss."""
        state = self.__dict__.get("_pass")
        self.__dict__["_pass"] = None
        if state is not None and "align" in state:
            self.finish_single_pass()
            return float(state["align"].detach())
        return float(self.mix_gradients(td))

    def after_update(self, td: TensorDictBase) -> None:
        self.update_doi(td)
