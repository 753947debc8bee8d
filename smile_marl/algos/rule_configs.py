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
:class:`TD3Config`       ``td3``                   ``algo.td3.*``
:class:`SACConfig`       ``sac``                   ``algo.sac.*``
:class:`HAPPOConfig`     ``happo``                 the on-policy group (heterogeneous
                                                   agents, the centralised critic)
:class:`MATD3Config`     ``matd3``                 ``algo.matd3.*``
:class:`MASACConfig`     ``masac``                 ``algo.masac.*``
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
    "HAPPOConfig",
    "JointLearnerSettings",
    "MASACConfig",
    "MASACSettings",
    "MATD3Config",
    "MATD3Settings",
    "ModelConfig",
    "OffPolicySettings",
    "OnPolicyConfig",
    "RuleConfig",
    "SACConfig",
    "SACSettings",
    "TD3Config",
    "TD3Settings",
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
class OffPolicySettings:
    """What every replay-based rule's settings hold (:mod:`smile_marl.algos.off_policy`)."""

    num_envs: int = setting(1, low=1, doc="robots stepped together (as many updates follow)")
    buffer_size: int = setting(1_000_000, low=1, doc="transitions the replay buffer holds")
    batch_size: int = setting(256, low=1)
    learning_starts: int = setting(25_000, low=0, doc="uniform random actions before this")
    updates_per_frame: int = setting(1, low=1, doc="gradient updates per frame collected (UTD)")
    actor_lr: float = setting(3.0e-4, low=0.0, open_low=True, high=1.0)
    critic_lr: float = setting(3.0e-4, low=0.0, open_low=True, high=1.0)
    polyak_tau: float = setting(0.005, low=0.0, open_low=True, high=1.0)
    hidden: list[int] = setting([256, 256])
    log_every: int = setting(5000, low=1, doc="frames per metrics.csv row")


@dataclass(kw_only=True)
class DDPGSettings(OffPolicySettings):
    """``algo.ddpg``: CleanRL's ``ddpg_continuous_action`` settings for MuJoCo."""

    exploration_noise: float = setting(0.1, low=0.0, high=10.0, doc="× half the control range")


@dataclass(kw_only=True)
class DDPGConfig(RuleConfig):
    """DDPG for the whole robot (``env.view=robot doi=none``)."""

    loss: str = "ddpg"
    checkpoint_every: int = setting(10, low=1, doc="log rows between checkpoints")
    ddpg: DDPGSettings = field(default_factory=DDPGSettings)


@dataclass(kw_only=True)
class TD3Settings(DDPGSettings):
    """``algo.td3``: CleanRL's ``td3_continuous_action`` settings for MuJoCo (Fujimoto et al.,
    2018): twin critics, target policy smoothing, delayed actor and target updates."""

    policy_noise: float = setting(
        0.2, low=0.0, high=10.0, doc="target smoothing noise std, × half the control range"
    )
    noise_clip: float = setting(0.5, low=0.0, high=10.0, doc="its clip, × half the range")
    policy_frequency: int = setting(
        2, low=1, doc="critic updates per actor and target update (the delay)"
    )


@dataclass(kw_only=True)
class TD3Config(RuleConfig):
    """TD3 for the whole robot (``env.view=robot doi=none``)."""

    loss: str = "td3"
    checkpoint_every: int = setting(10, low=1, doc="log rows between checkpoints")
    td3: TD3Settings = field(default_factory=TD3Settings)


@dataclass(kw_only=True)
class SACSettings(OffPolicySettings):
    """``algo.sac``: CleanRL's ``sac_continuous_action`` settings for MuJoCo (Haarnoja et al.,
    2018): twin critics, a tanh-Gaussian actor, the temperature tuned toward entropy −A."""

    learning_starts: int = setting(5_000, low=0, doc="uniform random actions before this")
    critic_lr: float = setting(1.0e-3, low=0.0, open_low=True, high=1.0)
    alpha_lr: float = setting(1.0e-3, low=0.0, open_low=True, high=1.0, doc="the temperature's")
    alpha_init: float = setting(1.0, low=0.0, open_low=True, doc="the initial temperature α")
    fixed_alpha: bool = setting(False, doc="keep α at alpha_init (else tuned: target entropy −A)")


@dataclass(kw_only=True)
class SACConfig(RuleConfig):
    """SAC for the whole robot (``env.view=robot doi=none``)."""

    loss: str = "sac"
    checkpoint_every: int = setting(10, low=1, doc="log rows between checkpoints")
    sac: SACSettings = field(default_factory=SACSettings)


@dataclass(kw_only=True)
class JointLearnerSettings:
    """What a per-joint off-policy rule adds (:mod:`smile_marl.algos.joint_learners`): the
    actors' parameter sharing and how the DoI method trains from replayed transitions."""

    share_params: bool = setting(
        False, doc="one actor for every joint (with a one-hot agent id), else one per joint"
    )
    predictor_lr: float = setting(
        1.0e-3, low=0.0, open_low=True, doc="Adam's lr for a DoI method's predictors (PODT's)"
    )
    graph_every: int = setting(
        1000, low=1, doc="updates between folds of a running graph (PODT's after_update)"
    )
    graph_batch: int = setting(
        4096, low=1, doc="the latest transitions each fold reads (PODT's batch)"
    )


@dataclass(kw_only=True)
class MATD3Settings(TD3Settings, JointLearnerSettings):
    """``algo.matd3``: TD3's settings (CleanRL's), one actor per joint on its DoI-weighted
    observation, twin critics on the robot's state and the joint action."""


@dataclass(kw_only=True)
class MATD3Config(RuleConfig):
    """MATD3 on the joint agents (``env.view=joints``, every ``doi=`` method)."""

    loss: str = "matd3"
    checkpoint_every: int = setting(10, low=1, doc="log rows between checkpoints")
    matd3: MATD3Settings = field(default_factory=MATD3Settings)


@dataclass(kw_only=True)
class MASACSettings(SACSettings, JointLearnerSettings):
    """``algo.masac``: SAC's settings (CleanRL's), one tanh-Gaussian actor per joint on its
    DoI-weighted observation, twin critics on the robot's state and the joint action, one
    temperature for the team (target entropy −(the robot's controls))."""


@dataclass(kw_only=True)
class MASACConfig(RuleConfig):
    """MASAC on the joint agents (``env.view=joints``, every ``doi=`` method)."""

    loss: str = "masac"
    checkpoint_every: int = setting(10, low=1, doc="log rows between checkpoints")
    masac: MASACSettings = field(default_factory=MASACSettings)


@dataclass(kw_only=True)
class HAPPOConfig(OnPolicyConfig):
    """``algo=happo`` (:mod:`smile_marl.algos.happo`): the on-policy group, PPO's defaults;
    the model must be heterogeneous (``share_params=false``) with the centralised critic."""

    loss: str = "happo"
    model: ModelConfig = field(default_factory=lambda: ModelConfig(critic="centralized"))

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.model.share_params:
            raise ValueError(
                "config algo.model.share_params: expected false with algo=happo (HAPPO updates "
                "heterogeneous agents one after another), got True"
            )
        if self.model.critic != "centralized":
            raise ValueError(
                "config algo.model.critic: expected centralized with algo=happo (HAPPO's critic "
                f"is V(s) of the robot's state), got {self.model.critic!r}"
            )
