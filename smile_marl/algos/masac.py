"""MASAC on the joint agents: SAC with one tanh-Gaussian actor per joint on its DoI-weighted
observation.

Each joint ``i`` samples ``a_i = tanh(u_i)``, ``u_i ~ N(loc_i(ŝ_i), scale_i(ŝ_i))`` in its
actuators' ranges (:class:`~smile_marl.algos.joint_nets.GaussianJointHead` after the run's
coordination module, every ``doi=`` method); the joint policy is the product of the agents'
(its log-probability the sum of theirs), and one temperature α is tuned for the team toward the
entropy −R (R: the robot's controls, the robot-level SAC's target). The twin critics
``Q_k(s, a_1 … a_n)`` see the robot's state and the joint action
(:mod:`smile_marl.algos.joint_learners`: what is centralised and why, and how the DoI methods
train from replayed transitions). Each update, CleanRL's ``sac_continuous_action`` order with
an actor step per update (the robot-level ``algo=sac``'s count):

1. the DoI predictors' step (PODT, A-PODT) on the batch;
2. the twin critics on the soft target
   ``r + γ·(1 − terminated)·(min_k Q'_k(s', a') − α·log π(a'|ŝ'))``,
   ``a'`` sampled from the current actors (SAC keeps target critics only);
3. the actors on ``α·log π(a|ŝ) − min_k Q_k(s, a)`` inside the coordination hooks (A-PODT's
   eq. 5 mixes the attention's gradient), then α on ``−α·(log π + target entropy)``;
4. the Polyak update of the target critics; every ``graph_every``-th update PODT's graph folds
   the latest transitions.

Exploration samples the policy (torch's global RNG); evaluation takes ``tanh(loc)``.

Configured by ``algo=masac`` (``configs/algo/masac.yaml``) with ``env.view=joints``.
"""

from __future__ import annotations

from typing import Any

import torch

from smile_marl.algos.joint_learners import JointLearnerBase
from smile_marl.algos.joint_nets import GaussianJointHead, MeanAction
from smile_marl.algos.rule_configs import MASACSettings

__all__ = ["METRICS", "MASACLearner", "acting_modules", "run_masac"]

METRICS = ("masac/alpha", "masac/alpha_loss")


class MASACLearner(JointLearnerBase):
    """MASAC's networks, optimisers, temperature and update (see the module docstring)."""

    def __init__(self, env: Any, s: Any, d: MASACSettings) -> None:
        from smile_marl.algos.skeleton import StateHooks

        def make_head(m: int, space: Any) -> GaussianJointHead:
            return GaussianJointHead(m, space, d.hidden, share=d.share_params)

        super().__init__(env, s, d, make_head, MeanAction, target_actor=False)
        self.log_alpha = torch.nn.Parameter(torch.tensor(float(d.alpha_init)).log())
        self.target_entropy = -float(self.space.n_real)
        self.alpha_optim = (
            None if d.fixed_alpha else torch.optim.Adam([self.log_alpha], lr=d.alpha_lr)
        )

        def set_log_alpha(value: float) -> None:
            with torch.no_grad():
                self.log_alpha.fill_(float(value))

        self.components |= {
            "log_alpha": StateHooks(lambda: float(self.log_alpha.detach()), set_log_alpha),
            "alpha_optim": self.alpha_optim,
        }

    @property
    def alpha(self) -> torch.Tensor:
        return self.log_alpha.detach().exp()

    def act(self, state: torch.Tensor) -> torch.Tensor:
        """The deterministic controls ``[N, n·A]`` (``tanh(loc)`` in the ranges)."""
        return self.flat(self.head.mean_action(self.enhanced(state)))

    def explore(self, state: torch.Tensor, noise: Any) -> torch.Tensor:
        """Controls sampled from the policy (torch's global RNG; ``noise`` is not used)."""
        return self.flat(self.head.sample(self.enhanced(state))[0])

    def update(self, batch: Any) -> dict[str, float]:
        td = self.transitions(batch)
        out = self.predictor_step(td)
        alpha = self.alpha
        with torch.no_grad():
            next_action, next_log_prob = self.head.sample(
                self.enhanced(batch["next", "observation"])
            )
        out["losses/value_loss"] = self.critic_step(batch, next_action, -alpha * next_log_prob)
        state = batch["observation"]
        seen: dict[str, torch.Tensor] = {}

        def actor_loss(enhanced: torch.Tensor) -> torch.Tensor:
            action, log_prob = self.head.sample(enhanced)
            q = torch.minimum(*(critic(state, action) for critic in self.critics))
            seen["log_prob"] = log_prob.detach()
            return (alpha * log_prob - q).mean()

        out |= self.actor_step(td, actor_loss)
        log_prob = seen["log_prob"]
        alpha_loss = -(self.log_alpha.exp() * (log_prob + self.target_entropy)).mean()
        if self.alpha_optim is not None:
            self.alpha_optim.zero_grad()
            alpha_loss.backward()
            self.alpha_optim.step()
        self.updates += 1
        self.update_targets()
        self.fold_graph()
        out |= {
            "losses/entropy": float(-log_prob.mean()),
            "masac/alpha": float(alpha),
            "masac/alpha_loss": float(alpha_loss.detach()),
        }
        return out


def acting_modules(s: Any, env: Any) -> tuple[Any, Any, Any]:
    """``(policy, coordination, deterministic actor)`` as :func:`run_masac` builds them (for
    :func:`~smile_marl.algos.trained.load_trained`; ``env``: a one-robot batched simulator)."""
    learner = MASACLearner(env, s, s.algo.masac)
    return learner.policy, learner.coord, MeanAction(learner.head)


def run_masac(opened: Any, s: Any, d: MASACSettings) -> dict[str, Any]:
    """Train with MASAC (``algo.loss=masac``) in the run dir ``opened`` (``smile-train``'s)."""
    from smile_marl.algos.off_policy import run_off_policy

    return run_off_policy(opened, s, d, lambda env: MASACLearner(env, s, d), name=s.method)
