"""The schemas of the shipped learning rules' config groups (``algo=<rule>``).

Each is a dataclass of :mod:`smile_marl.algos.schema` registered with Hydra's ConfigStore as
``algo/schema/<name>``; ``configs/algo/<rule>.yaml`` starts from it and sets only what differs
from its defaults. ``smile-train --cfg job`` prints the composed group.

=================  ==============================  ===========================================
schema             rules                           group
=================  ==============================  ===========================================
:class:`OnPolicyConfig`  ``ppo``, ``a2c``, ``reinforce``  collection, the loss, the optimiser,
                                                   the DoI predictors' lr, the model
:class:`CEMConfig`       ``cem``                   ``algo.cem.*``
:class:`DDPGConfig`      ``ddpg``                  ``algo.ddpg.*``
=================  ==============================  ===========================================

Every rule's group holds :class:`RuleConfig`'s keys (``loss``, ``eval``, ``checkpoint_every``); a
rule of yours declares its schema as a subclass (its own keys under ``algo.<rule>.*``, as CEM's)
and passes it to :func:`~smile_marl.algos.rules.register_rule`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from smile_marl.algos.schema import MISSING, setting

__all__ = [
    "ACTIVATIONS",
    "CRITICS",
    "CEMConfig",
    "CEMSettings",
    "DDPGConfig",
    "DDPGSettings",
    "EvalConfig",
    "ModelConfig",
    "OnPolicyConfig",
    "RuleConfig",
]

CRITICS = ("decentralized", "centralized")
ACTIVATIONS = ("tanh", "relu", "elu")


@dataclass(kw_only=True)
class EvalConfig:
    """``algo.eval``: the deterministic evaluations on held-out env seeds."""

    episodes: int = setting(5, low=1, doc="episodes per evaluation")
    every: int = setting(
        0, low=0, doc="frames between evaluations, logged as eval/return_mean (0: the final only)"
    )


@dataclass(kw_only=True)
class RuleConfig:
    """What every rule's group holds."""

    loss: str = setting(MISSING, doc="the learning rule (smile_marl.algos.rules)")
    eval: EvalConfig = field(default_factory=EvalConfig)
    checkpoint_every: int = setting(5, low=1, doc="iterations between checkpoints (and the end)")


@dataclass(kw_only=True)
class ModelConfig:
    """``algo.model``: the actors and the critic."""

    hidden: list[int] = setting([64, 64], doc="hidden widths of each MLP")
    activation: str = setting("tanh", choices=ACTIVATIONS)
    share_params: bool = setting(
        False, doc="one actor/critic for all joints (+ agent id), else one per joint (batched)"
    )
    init_log_std: float = setting(-0.5, doc="the Gaussian policy's initial log std")
    critic: str = setting(
        "decentralized",
        choices=CRITICS,
        doc="decentralized: a value per agent on its ŝ_i (IPPO); centralized: one value of the "
        "robot's state for all agents (MAPPO); doi=apodt sets centralized",
    )


@dataclass(kw_only=True)
class OnPolicyConfig(RuleConfig):
    """Multi-agent PPO, A2C and REINFORCE (TorchRL's ``IPPOLoss``/``MAPPOLoss``, ``A2CLoss``,
    ``ReinforceLoss``): the defaults are PPO's; iterations, steps per batch and minibatches are
    derived (:func:`smile_marl.algos.config.derive`)."""

    loss: str = "ppo"
    num_envs: int = setting(16, low=1, doc="robots stepped per call by the batched env")
    frames_per_batch: int = setting(4096, low=1, doc="frames per iteration (num_envs × steps)")
    epochs: int = setting(10, low=1, doc="passes over each batch")
    minibatch_size: int = setting(512, low=1, doc="frames per minibatch (a divisor of the batch)")
    lr: float = setting(3.0e-4, low=0.0, open_low=True, doc="Adam's learning rate")
    anneal_lr: bool = setting(True, doc="linear decay of lr to 0 over the run")
    max_grad_norm: float = setting(0.5, low=0.0, open_low=True)
    clip_epsilon: float = setting(0.2, low=0.0, open_low=True, high=1.0)
    entropy_coeff: float = setting(0.0, low=0.0)
    critic_coeff: float = setting(0.5, low=0.0)
    lmbda: float = setting(0.95, low=0.0, high=1.0, doc="GAE's λ")
    normalize_advantage: bool = True
    normalize_observations: bool = setting(
        True, doc='running mean/std of ("joint", "observation"), updated per batch'
    )
    scale_rewards: bool = setting(True, doc="rewards over the running std of the return")
    predictor_lr: float = setting(
        1.0e-3, low=0.0, open_low=True, doc="Adam's lr for a DoI method's predictors (PODT's)"
    )
    model: ModelConfig = field(default_factory=ModelConfig)

    def __post_init__(self) -> None:
        frames, num_envs, minibatch = self.frames_per_batch, self.num_envs, self.minibatch_size
        if frames % num_envs:
            raise ValueError(
                f"config algo.frames_per_batch: expected a multiple of algo.num_envs={num_envs}, "
                f"got {frames}"
            )
        if minibatch > frames:
            raise ValueError(
                f"config algo.minibatch_size: expected <= algo.frames_per_batch={frames}, "
                f"got {minibatch}"
            )
        if frames % minibatch:
            raise ValueError(
                f"config algo.minibatch_size: expected a divisor of algo.frames_per_batch="
                f"{frames}, got {minibatch}"
            )


def _elite_fraction(value: float) -> str | None:
    return None if 0.0 < value <= 1.0 else "a number in (0, 1]"


@dataclass(kw_only=True)
class CEMSettings:
    """``algo.cem``: the cross-entropy method's search (the paper's CEM baseline)."""

    population: int = setting(16, low=2, doc="candidates per generation, one episode each")
    elite_fraction: float = setting(
        0.25, check=_elite_fraction, doc="the best share refits the search distribution"
    )
    init_std: float = setting(0.5, low=1e-6, doc="initial std of every parameter")
    extra_std: float = setting(0.05, low=0.0, doc="added to the std, decaying to 0 over the run")

    def __post_init__(self) -> None:
        if self.elite_fraction < 1.0 / self.population:
            raise ValueError(
                f"config algo.cem.elite_fraction: expected a number in [1/algo.cem.population "
                f"= {1.0 / self.population:.4g}, 1] (at least one elite), got {self.elite_fraction}"
            )

    @property
    def elites(self) -> int:
        return max(1, round(self.population * self.elite_fraction))


@dataclass(kw_only=True)
class CEMConfig(RuleConfig):
    """The cross-entropy method on a linear policy for the whole robot (``env.view=robot
    doi=none``): its own keys under ``algo.cem``, and every rule's."""

    loss: str = "cem"
    checkpoint_every: int = setting(1, low=1, doc="generations between checkpoints")
    cem: CEMSettings = field(default_factory=CEMSettings)


@dataclass(kw_only=True)
class DDPGSettings:
    """``algo.ddpg``: CleanRL's ``ddpg_continuous_action`` settings for MuJoCo."""

    num_envs: int = setting(1, low=1, doc="robots stepped together (as many updates follow)")
    buffer_size: int = setting(1_000_000, low=1)
    batch_size: int = setting(256, low=1)
    learning_starts: int = setting(25_000, low=0, doc="uniform random actions before this")
    actor_lr: float = setting(3.0e-4, low=0.0, open_low=True, high=1.0)
    critic_lr: float = setting(3.0e-4, low=0.0, open_low=True, high=1.0)
    polyak_tau: float = setting(0.005, low=0.0, open_low=True, high=1.0)
    exploration_noise: float = setting(0.1, low=0.0, high=10.0, doc="× half the control range")
    hidden: list[int] = setting([256, 256])
    log_every: int = setting(5000, low=1, doc="frames per metrics.csv row")


@dataclass(kw_only=True)
class DDPGConfig(RuleConfig):
    """DDPG for the whole robot (``env.view=robot doi=none``)."""

    loss: str = "ddpg"
    checkpoint_every: int = setting(10, low=1, doc="log rows between checkpoints")
    ddpg: DDPGSettings = field(default_factory=DDPGSettings)
