"""SAC on the whole robot, with TorchRL's ``SACLoss`` (Haarnoja et al., 2018, the version
without a state-value network).

CleanRL's ``sac_continuous_action`` settings by default: 256×256 ReLU actor and twin critics,
Adam (actor lr 3e-4, critics and temperature 1e-3), batches of 256 from a replay buffer of up to
1M transitions, uniform random actions for the first 5k frames, one update per frame, Polyak
targets of the critics (τ = 0.005), the temperature α tuned toward the entropy −A (from α = 1).
The actor is a tanh-squashed Gaussian (TorchRL's ``TanhNormal`` scaled to the control range;
its std from TorchRL's ``NormalParamExtractor``, as in TorchRL's SAC example); it explores by
sampling and is evaluated at its deterministic action (the tanh of the mean).

Each update is TorchRL's SAC example's: one ``SACLoss`` call gives the critics' loss (the soft
TD(0) target from the target critics), the actor's loss (against the critics' detached
weights) and the temperature's loss; one backward pass of their sum, one step of each
optimiser, one Polyak update. CleanRL steps the actor and α twice every second update
(``policy_frequency=2``) and the critic first: the same number of actor steps per frame, here
from the weights before the critic's step.

Configured by ``algo=sac`` (``configs/algo/sac.yaml``) with ``env.view=robot doi=none``.
"""

from __future__ import annotations

from typing import Any

from smile_marl.algos.rule_configs import SACSettings

__all__ = ["SACLearner", "run_sac"]

METRICS = ("sac/alpha", "sac/alpha_loss")


class SACLearner:
    """SAC's networks, TorchRL ``SACLoss``, optimisers and target updates.

    ``update(batch)`` takes the replayed TensorDict (``observation [B, S]``, ``action [B, A]``,
    ``("next", "observation")``, ``("next", "reward") [B, 1]``, ``("next", "terminated")``,
    ``("next", "done")``) and returns ``losses/policy_loss``, ``losses/value_loss`` and
    ``losses/entropy`` (the policy's entropy estimate, the batch's mean ``−log π``) and
    :data:`METRICS` (α and its loss). Networks are made in
    the order actor, critics.
    """

    def __init__(
        self, S: int, A: int, low: Any, high: Any, d: SACSettings, *, gamma: float
    ) -> None:
        import torch
        from tensordict.nn import TensorDictModule
        from torchrl.data import Bounded
        from torchrl.modules import ProbabilisticActor
        from torchrl.modules.distributions import TanhNormal
        from torchrl.objectives import SACLoss, SoftUpdate, ValueEstimators

        from smile_marl.algos.robot_nets import GaussianHead, QCritic

        spec = Bounded(low, high, shape=(A,))
        self.policy = ProbabilisticActor(
            TensorDictModule(
                GaussianHead(S, A, d.hidden), in_keys=["observation"], out_keys=["loc", "scale"]
            ),
            in_keys=["loc", "scale"],
            spec=spec,
            distribution_class=TanhNormal,
            distribution_kwargs={"low": low, "high": high},
        )
        critic = TensorDictModule(
            QCritic(S, A, d.hidden),
            in_keys=["observation", "action"],
            out_keys=["state_action_value"],
        )
        self.loss = SACLoss(
            self.policy,
            critic,
            num_qvalue_nets=2,
            loss_function="l2",
            alpha_init=d.alpha_init,
            fixed_alpha=d.fixed_alpha,
            action_spec=spec,
            deactivate_vmap=True,  # a loop over the twin critics: vmap costs ~20% more on CPU
        )
        self.loss.make_value_estimator(ValueEstimators.TD0, gamma=gamma)
        self.target = SoftUpdate(self.loss, tau=d.polyak_tau)
        actor_params = list(self.loss.actor_network_params.values(True, True))
        critic_params = list(self.loss.qvalue_network_params.values(True, True))
        self.actor_optim = torch.optim.Adam(actor_params, lr=d.actor_lr)
        self.critic_optim = torch.optim.Adam(critic_params, lr=d.critic_lr)
        self.alpha_optim = (
            None if d.fixed_alpha else torch.optim.Adam([self.loss.log_alpha], lr=d.alpha_lr)
        )
        self.learning_rate = d.actor_lr
        self.components = {
            "loss": self.loss,
            "actor_optim": self.actor_optim,
            "critic_optim": self.critic_optim,
            "alpha_optim": self.alpha_optim,
        }

    def _actions(self, state: Any, kind: Any) -> Any:
        from tensordict import TensorDict
        from torchrl.envs.utils import set_exploration_type

        with set_exploration_type(kind):
            td = self.policy(TensorDict({"observation": state}, batch_size=state.shape[:-1]))
        return td["action"]

    def act(self, state: Any) -> Any:
        """The deterministic controls ``[N, A]`` (the tanh of the Gaussian's mean, scaled)."""
        from torchrl.envs.utils import ExplorationType

        return self._actions(state, ExplorationType.DETERMINISTIC)

    def explore(self, state: Any, noise: Any) -> Any:
        """Controls sampled from the policy (torch's global RNG; ``noise`` is not used)."""
        from torchrl.envs.utils import ExplorationType

        return self._actions(state, ExplorationType.RANDOM)

    def update(self, batch: Any) -> dict[str, float]:
        out = self.loss(batch)
        optims = [self.actor_optim, self.critic_optim, self.alpha_optim]
        for optim in optims:
            if optim is not None:
                optim.zero_grad()
        (out["loss_actor"] + out["loss_qvalue"] + out["loss_alpha"]).backward()
        for optim in optims:
            if optim is not None:
                optim.step()
        self.target.step()
        return {
            "losses/policy_loss": float(out["loss_actor"].detach()),
            "losses/value_loss": float(out["loss_qvalue"].detach()),
            "sac/alpha": float(out["alpha"]),
            "sac/alpha_loss": float(out["loss_alpha"].detach()),
            "losses/entropy": float(out["entropy"]),
        }


def run_sac(opened: Any, s: Any, d: SACSettings) -> dict[str, Any]:
    """Train with SAC (``algo.loss=sac``) in the run dir ``opened`` (``smile-train``'s)."""
    from smile_marl.algos.off_policy import robot_bounds, run_off_policy

    def make(env: Any) -> SACLearner:
        low, high = robot_bounds(env)
        return SACLearner(env.layout.state_dim, len(low), low, high, d, gamma=s.gamma)

    return run_off_policy(opened, s, d, make, name="sac")
