"""MATD3 on the joint agents: TD3 with one actor per joint on its DoI-weighted observation.

Each joint ``i`` acts ``a_i = μ_i(ŝ_i)``
(:class:`~smile_marl.algos.joint_nets.DeterministicJointHead` after the run's coordination
module, every ``doi=`` method); the twin critics ``Q_k(s, a_1 … a_n)`` see the robot's
state and the joint action
(:mod:`smile_marl.algos.joint_learners`: what is centralised and why, and how the DoI methods
train from replayed transitions). TD3's update as the robot-level ``algo=td3`` and CleanRL's
``td3_continuous_action``, with its defaults:

1. the DoI predictors' step (PODT, A-PODT) on the batch;
2. the twin critics on ``r + γ·(1 − terminated)·min_k Q'_k(s', clip(μ'(ŝ') + ε))``, ``ε`` the
   target policy smoothing noise (``policy_noise``, clipped to ``noise_clip``, × each control's
   half range);
3. every ``policy_frequency``-th update: the actors on ``−Q_1(s, μ(ŝ))`` inside the coordination
   hooks (A-PODT's eq. 5 mixes the attention's gradient), then the Polyak update of the targets;
4. every ``graph_every``-th update: PODT's running graph folds the latest transitions.

Exploration as TD3: Gaussian noise (``exploration_noise`` × half the range) on each control.
The per-update cost over ``td3``: the agents' observations gathered from the robot's states,
the coordination module's forward (and backward, for a learned graph) on the actor's and the
target's passes, and the predictors' step.

Configured by ``algo=matd3`` (``configs/algo/matd3.yaml``) with ``env.view=joints``.
"""

from __future__ import annotations

from typing import Any

import torch

from smile_marl.algos.joint_learners import JointLearnerBase
from smile_marl.algos.joint_nets import DeterministicJointHead
from smile_marl.algos.rule_configs import MATD3Settings

__all__ = ["MATD3Learner", "acting_modules", "run_matd3"]


class MATD3Learner(JointLearnerBase):
    """MATD3's networks, optimisers and update (see the module docstring)."""

    def __init__(self, env: Any, s: Any, d: MATD3Settings) -> None:
        def make_head(m: int, space: Any) -> DeterministicJointHead:
            return DeterministicJointHead(m, space, d.hidden, share=d.share_params)

        super().__init__(env, s, d, make_head, lambda head: head, target_actor=True)

    def act(self, state: torch.Tensor) -> torch.Tensor:
        """The deterministic controls ``[N, n·A]`` for robot states ``[N, S]``."""
        return self.flat(self.head(self.enhanced(state)))

    def explore(self, state: torch.Tensor, noise: Any) -> torch.Tensor:
        """The actors' controls plus Gaussian noise (``exploration_noise`` × half each
        control's range), clipped to the range; ``[N, n·A]``."""
        action = self.head(self.enhanced(state))
        eps = torch.as_tensor(noise(tuple(action.shape)), dtype=torch.float32)
        noisy = action + eps * self.d.exploration_noise * self.space.scale
        return self.flat(self.space.clamp(noisy))

    def update(self, batch: Any) -> dict[str, float]:
        d, space = self.d, self.space
        td = self.transitions(batch)
        out = self.predictor_step(td)
        with torch.no_grad():
            nxt = self.target_head(self.enhanced(batch["next", "observation"], target=True))
            eps = torch.randn_like(nxt) * d.policy_noise
            eps = eps.clamp(-d.noise_clip, d.noise_clip) * space.scale
            next_action = space.clamp(nxt + eps)
        out["losses/value_loss"] = self.critic_step(batch, next_action)
        self.updates += 1
        if self.updates % d.policy_frequency == 0:
            state = batch["observation"]
            q1 = self.critics[0]
            out |= self.actor_step(td, lambda enhanced: -q1(state, self.head(enhanced)).mean())
            self.update_targets()
        self.fold_graph()
        return out


def acting_modules(s: Any, env: Any) -> tuple[Any, Any, Any]:
    """``(policy, coordination, deterministic actor)`` as :func:`run_matd3` builds them (for
    :func:`~smile_marl.algos.trained.load_trained`; ``env``: a one-robot batched simulator)."""
    learner = MATD3Learner(env, s, s.algo.matd3)
    return learner.policy, learner.coord, learner.head


def run_matd3(opened: Any, s: Any, d: MATD3Settings) -> dict[str, Any]:
    """Train with MATD3 (``algo.loss=matd3``) in the run dir ``opened`` (``smile-train``'s)."""
    from smile_marl.algos.off_policy import run_off_policy

    return run_off_policy(opened, s, d, lambda env: MATD3Learner(env, s, d), name=s.method)
