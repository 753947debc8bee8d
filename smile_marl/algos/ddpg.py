"""DDPG, the paper's off-policy baseline, on the whole robot, with TorchRL's ``DDPGLoss``.

CleanRL's ``ddpg_continuous_action`` settings by default: 256×256 ReLU actor and critic, Adam
(lr 3e-4), a replay buffer of up to 1M transitions, batches of 256, γ from the env config, target
networks by Polyak averaging (τ = 0.005, TorchRL's ``SoftUpdate``), Gaussian exploration noise
(std 0.1), uniform random actions for the first ``learning_starts`` frames, and **one gradient
update per frame** (``num_envs`` robots step together and ``num_envs`` updates follow).

One difference from CleanRL: every update steps the critic, the actor and the target networks,
as in Lillicrap et al.'s DDPG. CleanRL's script steps the actor and the targets on every second
update only (``policy_frequency=2``, the delayed policy update TD3 introduced), and takes the
actor's gradient after the critic's step, where here both gradients read the same weights.

The run dir is ``smile-train``'s: resolved config, ``metrics.csv`` (one row per ``log_every``
frames), atomic checkpoints (networks, optimisers, the replay buffer, RNGs: resume continues the
run), ``eval.json`` from the deterministic actor, the learning curve. Configured by
``algo=ddpg`` (``configs/algo/ddpg.yaml``) with ``env.view=robot doi=none``.
"""

from __future__ import annotations

from typing import Any

from smile_marl.algos.off_policy import GaussianExploration
from smile_marl.algos.rule_configs import DDPGSettings

__all__ = ["DDPGLearner", "run_ddpg"]


class DDPGLearner(GaussianExploration):
    """DDPG's networks, TorchRL ``DDPGLoss``, optimisers and target updates: one update per call.

    ``actor`` maps ``[..., S]`` robot states to ``[..., A]`` controls in ``[low, high]`` (a tanh
    squashed MLP); the critic maps ``(state, action)`` to ``[..., 1]``. ``update(batch)`` takes a
    TensorDict of ``batch_size`` transitions with keys ``observation [B, S]``, ``action [B, A]``,
    ``("next", "observation") [B, S]``, ``("next", "reward") [B, 1]``, ``("next", "terminated")``
    and ``("next", "done")`` (``[B, 1]`` bool; the TD(0) target bootstraps unless done) and makes
    one critic step, one actor step (both gradients from the weights before either step) and one
    Polyak update of the target networks; it returns ``losses/policy_loss`` and
    ``losses/value_loss`` (floats, by metric name).
    Networks are made in that order (actor, critic), so the global torch seed fixes them.
    """

    def __init__(
        self, S: int, A: int, low: Any, high: Any, d: DDPGSettings, *, gamma: float
    ) -> None:
        import torch
        from tensordict.nn import TensorDictModule
        from torchrl.objectives import DDPGLoss, SoftUpdate, ValueEstimators

        from smile_marl.algos.robot_nets import QCritic, SquashedActor

        scale = (high - low) / 2
        self.actor = SquashedActor(S, A, low, high, d.hidden)
        self.critic = QCritic(S, A, d.hidden)
        actor = TensorDictModule(self.actor, in_keys=["observation"], out_keys=["action"])
        critic = TensorDictModule(
            self.critic, in_keys=["observation", "action"], out_keys=["state_action_value"]
        )
        self.loss = DDPGLoss(actor, critic, delay_actor=True, delay_value=True, loss_function="l2")
        self.loss.make_value_estimator(ValueEstimators.TD0, gamma=gamma)
        self.target = SoftUpdate(self.loss, tau=d.polyak_tau)
        # fused: one kernel per step instead of per-tensor ops (the same update rule)
        actor_params = list(self.loss.actor_network_params.values(True, True))
        critic_params = list(self.loss.value_network_params.values(True, True))
        self.actor_optim = torch.optim.Adam(actor_params, lr=d.actor_lr, fused=True)
        self.critic_optim = torch.optim.Adam(critic_params, lr=d.critic_lr, fused=True)

        self.low, self.high, self.scale, self.noise_std = low, high, scale, d.exploration_noise
        self.learning_rate = d.actor_lr
        self.components = {
            "loss": self.loss,
            "actor_optim": self.actor_optim,
            "critic_optim": self.critic_optim,
        }

    def update(self, batch: Any) -> dict[str, float]:
        out = self.loss(batch)
        self.critic_optim.zero_grad()
        self.actor_optim.zero_grad()
        out["loss_value"].backward()
        out["loss_actor"].backward()  # before any step: both graphs read the weights
        self.critic_optim.step()
        self.actor_optim.step()
        self.target.step()
        return {
            "losses/policy_loss": float(out["loss_actor"].detach()),
            "losses/value_loss": float(out["loss_value"].detach()),
        }


def run_ddpg(opened: Any, s: Any, d: DDPGSettings) -> dict[str, Any]:
    """Train with DDPG (``algo.loss=ddpg``) in the run dir ``opened`` (``smile-train``'s)."""
    from smile_marl.algos.off_policy import robot_bounds, run_off_policy

    def make(env: Any) -> DDPGLearner:
        low, high = robot_bounds(env)
        return DDPGLearner(env.layout.state_dim, len(low), low, high, d, gamma=s.gamma)

    return run_off_policy(opened, s, d, make, name="ddpg")
