"""TD3 on the whole robot, with TorchRL's ``TD3Loss`` (Fujimoto et al., 2018).

CleanRL's ``td3_continuous_action`` settings by default: 256×256 ReLU actor and twin critics,
Adam (lr 3e-4 both), batches of 256 from a replay buffer of up to 1M transitions, γ from the env
config, Gaussian exploration noise (std 0.1 × half the control range), uniform random actions
for the first 25k frames, one update per frame. Each update steps the twin critics on the TD(0)
target ``r + γ·(1 − terminated)·min_k Q'_k(s', clip(μ'(s') + ε))``, ``ε`` clipped Gaussian noise
(std 0.2, clip 0.5: the target policy smoothing); every ``policy_frequency``-th update (2) it
then steps the actor on ``−Q_1(s, μ(s))`` with the critics just updated, and moves the target
networks by Polyak averaging (τ = 0.005, TorchRL's ``SoftUpdate``): CleanRL's order exactly.

TorchRL's ``TD3Loss`` draws the smoothing noise in action units; here ``policy_noise`` and
``noise_clip`` are multiplied by half the control range (the mean over the controls, so CleanRL's
values on every robot whose range is ±1: HalfCheetah, Hopper, Walker2d, Ant), and the loss is
the squared error (``loss_function="l2"``, CleanRL's MSE; TorchRL's default is smooth L1).

Configured by ``algo=td3`` (``configs/algo/td3.yaml``) with ``env.view=robot doi=none``.
"""

from __future__ import annotations

from typing import Any

from smile_marl.algos.off_policy import GaussianExploration
from smile_marl.algos.rule_configs import TD3Settings

__all__ = ["TD3Learner", "run_td3"]


class TD3Learner(GaussianExploration):
    """TD3's networks, TorchRL ``TD3Loss``, optimisers and target updates.

    ``update(batch)`` takes the replayed TensorDict (``observation [B, S]``, ``action [B, A]``,
    ``("next", "observation")``, ``("next", "reward") [B, 1]``, ``("next", "terminated")``,
    ``("next", "done")``) and makes one critic step, and on every ``policy_frequency``-th call
    one actor step and one Polyak update; it returns ``losses/value_loss`` (the sum over the
    twin critics, as TorchRL reports it) and, when the actor stepped, ``losses/policy_loss``.
    Networks are made in the order actor, critics, so the global torch seed fixes them.
    """

    def __init__(
        self, S: int, A: int, low: Any, high: Any, d: TD3Settings, *, gamma: float
    ) -> None:
        import torch
        from tensordict.nn import TensorDictModule
        from torchrl.objectives import SoftUpdate, TD3Loss, ValueEstimators

        from smile_marl.algos.robot_nets import QCritic, SquashedActor
        from smile_marl.algos.skeleton import StateHooks

        self.d = d
        self.low, self.high, self.scale = low, high, (high - low) / 2
        self.noise_std = d.exploration_noise
        self.actor = SquashedActor(S, A, low, high, d.hidden)
        actor = TensorDictModule(self.actor, in_keys=["observation"], out_keys=["action"])
        critic = TensorDictModule(
            QCritic(S, A, d.hidden),
            in_keys=["observation", "action"],
            out_keys=["state_action_value"],
        )
        half = float(self.scale.mean())
        self.loss = TD3Loss(
            actor,
            critic,
            bounds=(low, high),
            num_qvalue_nets=2,
            policy_noise=d.policy_noise * half,
            noise_clip=d.noise_clip * half,
            loss_function="l2",
            deactivate_vmap=True,  # a loop over the twin critics: vmap costs ~20% more on CPU
        )
        self.loss.make_value_estimator(ValueEstimators.TD0, gamma=gamma)
        self.target = SoftUpdate(self.loss, tau=d.polyak_tau)
        actor_params = list(self.loss.actor_network_params.values(True, True))
        critic_params = list(self.loss.qvalue_network_params.values(True, True))
        self.actor_optim = torch.optim.Adam(actor_params, lr=d.actor_lr, fused=True)
        self.critic_optim = torch.optim.Adam(critic_params, lr=d.critic_lr, fused=True)
        self.updates = 0

        def set_updates(n: int) -> None:
            self.updates = int(n)

        self.learning_rate = d.actor_lr
        self.components = {
            "loss": self.loss,
            "actor_optim": self.actor_optim,
            "critic_optim": self.critic_optim,
            "updates": StateHooks(lambda: self.updates, set_updates),
        }

    def update(self, batch: Any) -> dict[str, float]:
        value_loss, _ = self.loss.value_loss(batch)
        self.critic_optim.zero_grad()
        value_loss.backward()
        self.critic_optim.step()
        self.updates += 1
        out = {"losses/value_loss": float(value_loss.detach())}
        if self.updates % self.d.policy_frequency == 0:
            actor_loss, _ = self.loss.actor_loss(batch)
            self.actor_optim.zero_grad()
            actor_loss.backward()
            self.actor_optim.step()
            self.target.step()
            out["losses/policy_loss"] = float(actor_loss.detach())
        return out


def run_td3(opened: Any, s: Any, d: TD3Settings) -> dict[str, Any]:
    """Train with TD3 (``algo.loss=td3``) in the run dir ``opened`` (``smile-train``'s)."""
    from smile_marl.algos.off_policy import robot_bounds, run_off_policy

    def make(env: Any) -> TD3Learner:
        low, high = robot_bounds(env)
        return TD3Learner(env.layout.state_dim, len(low), low, high, d, gamma=s.gamma)

    return run_off_policy(opened, s, d, make, name="td3")
