"""What the per-joint off-policy rules (MATD3, MASAC) share: the agents' observations from
replayed robot states, the coordination module and its training from replayed transitions, the
twin centralised critics and their target copies.

**What is centralised.** Each joint's actor sees only its DoI-weighted observation ``ŝ_i`` (the
coordination module's, :mod:`smile_marl.coordination`); the twin critics see the robot's state
and the joint action, ``Q_k(s, a_1 … a_n)``: the MATD3/MASAC choice (Ackermann et al., 2019;
one centralised critic pair for a team reward, MADDPG's critic), not FACMAC's factored critic
with a mixer (Peng et al., 2021), since the team reward is one number and a mixer would add a
second learned structure beside the graph this package studies. Every agent's actor is updated
by the gradient of the same ``Q_1(s, a)`` through its own action.

**The DoI methods' training, from replayed transitions** (the coordination module's hooks,
:class:`~smile_marl.coordination.CoordinationModule`, whatever the method):

* predictors (PODT's, A-PODT's): one Adam step (``predictor_lr``) of ``predictor_loss`` on each
  update's batch, before the critics' step, as the on-policy loop trains them before the policy;
* the actor step runs inside ``minibatch_pass``; ``auxiliary_loss`` is added to the actor's
  loss; ``after_backward`` (A-PODT's eq. 5) between its backward pass and the optimiser step:
  the policy gradient of eq. 5 is the actor's ``−Q_1(s, μ(ŝ))``;
* ``after_update`` (PODT's running graph) every ``graph_every`` updates on the latest
  ``graph_batch`` transitions collected, not on a uniform replay batch: PODT folds the errors of
  the current behaviour, as the on-policy loop folds the batch it has just collected (a 1M-row
  buffer is mostly old data), and about as often (1000 frames at one update per frame).

The critics' TD target uses target copies of the whole actor (its coordination module
included: the attention is part of the policy being bootstrapped) and of the critics, moved by
Polyak averaging; the coordination module's buffers (PODT's graph) are copied, not averaged
(they are estimates, not parameters).
"""

from __future__ import annotations

import copy
from typing import Any

import torch
from tensordict import TensorDict
from torch import nn

from smile_marl.algos.joint_nets import CentralQ, JointActionSpace, JointObservations

__all__ = ["JointLearnerBase", "polyak_"]

G = "joint"


@torch.no_grad()
def polyak_(target: nn.Module, online: nn.Module, tau: float) -> None:
    """``θ' ← (1 − τ)·θ' + τ·θ`` for every parameter; buffers copied."""
    tp, op = list(target.parameters()), list(online.parameters())
    if tp:  # (a fixed graph has none)
        torch._foreach_lerp_(tp, op, tau)
    for tb, ob in zip(target.buffers(), online.buffers(), strict=True):
        tb.copy_(ob)


class JointLearnerBase:
    """The shared half of :class:`~smile_marl.algos.matd3.MATD3Learner` and
    :class:`~smile_marl.algos.masac.MASACLearner`.

    Built in this order (the global torch seed fixes them): the coordination module, the
    actors' head (``make_head(enhanced_dim, space)``), the twin critics; then the target copies
    (of the actor too where ``target_actor``: TD3's, not SAC's).
    ``policy`` is the acting TorchRL module, ``TensorDictSequential(coordination, actor)``:
    ``(joint, observation) → (joint, enhanced_observation), (joint, doi), (joint, action)``
    (deterministic), the checkpoint's ``"policy"`` that ``smile-explain`` reads.
    """

    def __init__(
        self, env: Any, s: Any, d: Any, make_head: Any, acting: Any, *, target_actor: bool
    ) -> None:
        from tensordict.nn import TensorDictModule, TensorDictSequential

        from smile_marl import coordination
        from smile_marl.algos.skeleton import StateHooks

        self.d, self.gamma = d, s.gamma
        layout = env.layout
        self.space = JointActionSpace(env)
        self.n, self.A = self.space.n_agents, self.space.width
        self.observations = JointObservations(layout)
        kwargs = coordination.env_kwargs(
            s.method,
            dict(s.doi_kwargs, group=G),
            n_agents=self.n,
            action_dim=self.A,
            adjacency=torch.as_tensor(env.agent_adjacency),
        )
        self.coord = coordination.make(
            s.method,
            n_agents=self.n,
            local_dim=layout.local_dim,
            global_dim=layout.global_dim,
            **kwargs,
        )
        self.head = make_head(self.coord.enhanced_dim, self.space)
        self.policy = TensorDictSequential(
            self.coord,
            TensorDictModule(
                acting(self.head), in_keys=[(G, "enhanced_observation")], out_keys=[(G, "action")]
            ),
        )
        S = layout.state_dim
        self.critics = nn.ModuleList(
            [CentralQ(S, self.space, d.hidden), CentralQ(S, self.space, d.hidden)]
        )
        # TD3 bootstraps from a target actor; SAC from the online one (its critics only)
        self.target_coord = copy.deepcopy(self.coord) if target_actor else None
        self.target_head = copy.deepcopy(self.head) if target_actor else None
        self.target_critics = copy.deepcopy(self.critics)
        for p in self._targets().parameters():
            p.requires_grad_(False)

        predictor = self.coord.predictor_parameters()
        ids = {id(p) for p in predictor}
        actor_params = [p for p in self.policy.parameters() if id(p) not in ids]
        self.actor_optim = torch.optim.Adam(actor_params, lr=d.actor_lr, fused=True)
        self.critic_optim = torch.optim.Adam(self.critics.parameters(), lr=d.critic_lr, fused=True)
        self.pred_optim = (
            torch.optim.Adam(predictor, lr=d.predictor_lr, fused=True) if predictor else None
        )
        base = coordination.CoordinationModule
        self.folds_graph = type(self.coord).after_update is not base.after_update
        self.updates = 0
        self.replay: Any = None
        self.learning_rate = d.actor_lr

        def set_updates(n: int) -> None:
            self.updates = int(n)

        self.components: dict[str, Any] = {
            "policy": self.policy,
            "critics": self.critics,
            "targets": self._targets(),
            "actor_optim": self.actor_optim,
            "critic_optim": self.critic_optim,
            "pred_optim": self.pred_optim,
            "updates": StateHooks(lambda: self.updates, set_updates),
        }

    def _targets(self) -> nn.ModuleDict:
        targets = {"coord": self.target_coord, "head": self.target_head}
        return nn.ModuleDict(
            {**{k: v for k, v in targets.items() if v is not None}, "critics": self.target_critics}
        )

    # -- the loop's protocol ---------------------------------------------------------------
    def bind_replay(self, replay: Any) -> None:
        """The run's replay buffer, for the graph's folds (:meth:`Replay.latest`)."""
        self.replay = replay

    def enhanced(self, state: torch.Tensor, *, target: bool = False) -> torch.Tensor:
        """``[*B, S]`` robot states → the enhanced observations ``[*B, n, M]``."""
        coord = self.target_coord if target and self.target_coord is not None else self.coord
        return coord.coordinate(self.observations(state))[0]

    def flat(self, action: torch.Tensor) -> torch.Tensor:
        """``[*B, n, A]`` → the ``[*B, n·A]`` action the batched env steps with."""
        return action.flatten(-2)

    def transitions(self, batch: Any) -> TensorDict:
        """A replayed batch as the coordination hooks read it: ``(joint, observation)``,
        ``(joint, action)``, ``("next", joint, observation)`` (and the robot's fields)."""
        B = batch.batch_size[0]
        return TensorDict(
            {
                (G, "observation"): self.observations(batch["observation"]),
                (G, "action"): batch["action"].view(B, self.n, self.A),
                ("next", G, "observation"): self.observations(batch["next", "observation"]),
            },
            batch_size=[B],
        )

    # -- one update, in parts --------------------------------------------------------------
    def predictor_step(self, td: TensorDict) -> dict[str, float]:
        if self.pred_optim is None:
            return {}
        self.pred_optim.zero_grad()
        loss = self.coord.predictor_loss(td)
        loss.backward()
        self.pred_optim.step()
        return {"doi/prediction_error": float(loss.detach())}

    def critic_step(self, batch: Any, next_action: torch.Tensor, bonus: Any = None) -> float:
        """One step of the twin critics on ``r + γ(1 − terminated)(min_k Q'_k(s', a') + bonus)``
        (``bonus``: SAC's ``−α·log π(a'|s')``)."""
        state, nxt = batch["observation"], batch["next", "observation"]
        B = state.shape[0]
        action = batch["action"].view(B, self.n, self.A)
        with torch.no_grad():
            q1, q2 = (q(nxt, next_action) for q in self.target_critics)
            q_next = torch.minimum(q1, q2)
            if bonus is not None:
                q_next = q_next + bonus
            alive = 1.0 - batch["next", "terminated"].float()
            y = batch["next", "reward"] + self.gamma * alive * q_next
        loss = sum(((q(state, action) - y).square().mean() for q in self.critics), torch.zeros(()))
        self.critic_optim.zero_grad()
        loss.backward()
        self.critic_optim.step()
        return float(loss.detach())

    def actor_step(self, td: TensorDict, actor_loss: Any) -> dict[str, float]:
        """One actor step with the coordination hooks: ``actor_loss(enhanced, doi)`` → the
        loss, computed inside ``minibatch_pass`` on ``td``'s observations."""
        with self.coord.minibatch_pass():
            out = self.coord(td.select((G, "observation")))
            doi = out.get((G, "doi"))
            loss = actor_loss(out.get((G, "enhanced_observation")))
        total = loss
        extra = self.coord.auxiliary_loss(td)
        if extra is not None:
            total = total + extra
        self.actor_optim.zero_grad()
        total.backward()
        aligned = self.coord.after_backward(td)
        self.actor_optim.step()
        from smile_marl.coordination import doi_diagnostics

        stats = doi_diagnostics(doi)
        metrics = {
            "losses/policy_loss": float(loss.detach()),
            "doi/row_entropy": stats["row_entropy"],
            "doi/off_diagonal_mass": stats["off_diagonal_mass"],
            "doi/links": stats["links"],
        }
        if aligned is not None:
            metrics["doi/alignment_loss"] = float(aligned)
        return {**metrics, **self.coord.metric_values()}  # the method's own (doi/<method>/…)

    def update_targets(self) -> None:
        tau = self.d.polyak_tau
        if self.target_coord is not None and self.target_head is not None:
            polyak_(self.target_coord, self.coord, tau)
            polyak_(self.target_head, self.head, tau)
        polyak_(self.target_critics, self.critics, tau)

    def fold_graph(self) -> None:
        """Every ``graph_every`` updates: ``after_update`` on the latest transitions."""
        if not self.folds_graph or self.updates % self.d.graph_every or self.replay is None:
            return
        with torch.no_grad():
            self.coord.after_update(self.transitions(self.replay.latest(self.d.graph_batch)))
