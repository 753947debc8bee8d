"""What a run of a learning rule reads: the validated settings that
:func:`smile_marl.algos.config.derive` returns (frozen dataclasses; the rules' modules import
them from here, not from the validation)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

__all__ = ["CollectorSettings", "OnPolicySettings", "RunSettings", "TrainSettings"]


@dataclass(frozen=True)
class CollectorSettings:
    """Where an on-policy run collects (``collector=``): ``local`` (the trainer's process) or
    ``ray`` (``workers`` Ray actors of ``cpus_per_worker`` CPUs on the Ray at ``address``, None:
    a local Ray started for the run)."""

    name: str = "local"
    workers: int = 1
    cpus_per_worker: int = 1
    address: str | None = None


@dataclass(frozen=True, kw_only=True)
class RunSettings:
    """What every learning rule's run needs, validated: the robot, the DoI method, the budget,
    seed, device, threads, logger, evaluation and checkpoints, and ``algo``, the rule's group
    as its schema's instance (:class:`~smile_marl.algos.rule_configs.CEMConfig`, a plugin's:
    ``s.algo.cem.population``)."""

    env_name: str
    env_id: str
    view: str
    env_kwargs: dict[str, Any]
    max_cycles: int
    gamma: float
    method: str
    loss: str
    doi_kwargs: dict[str, Any]
    total_frames: int
    seed: int
    device: str
    threads: int
    logger: dict[str, Any]
    eval_episodes: int
    eval_every: int  # frames between periodic evaluations (0: only the final one)
    checkpoint_every: int
    resume: bool = False
    overwrite: bool = False
    progress: bool = True
    collector: CollectorSettings = CollectorSettings()
    algo: Any = None
    metrics: tuple[str, ...] = ()  # the rule's and the DoI method's own (metrics.csv's last)

    @property
    def on_policy(self) -> bool:
        """These are :class:`OnPolicySettings` (the rule's schema is the on-policy one)."""
        return False


@dataclass(frozen=True, kw_only=True)
class OnPolicySettings(RunSettings):
    """A run of the on-policy loop (PPO, A2C, REINFORCE, a plugin's loss): the run's settings
    and :class:`~smile_marl.algos.rule_configs.OnPolicyConfig`'s, flat, with the values derived
    from them."""

    num_envs: int
    frames_per_batch: int
    epochs: int
    minibatch_size: int
    lr: float
    anneal_lr: bool
    max_grad_norm: float
    clip_epsilon: float
    entropy_coeff: float
    critic_coeff: float
    lmbda: float
    normalize_advantage: bool
    normalize_observations: bool
    scale_rewards: bool
    predictor_lr: float
    hidden: tuple[int, ...]
    activation: str
    share_params: bool
    init_log_std: float
    critic: str
    # derived
    steps_per_batch: int = field(default=0)
    iterations: int = field(default=0)
    minibatches: int = field(default=0)
    #: the rule's ``build(policy, critic, ppo_cls, settings)`` → its TorchRL loss
    #: (:attr:`~smile_marl.algos.rules.LearningRule.build_loss`)
    build_loss: Callable[[Any, Any, type, Any], Any] | None = field(
        default=None, compare=False, repr=False
    )
    #: the rule's update in place of PPO's minibatches (HAPPO's), or None
    #: (:attr:`~smile_marl.algos.rules.LearningRule.policy_update`)
    policy_update: Callable[..., Any] | None = field(default=None, compare=False, repr=False)

    @property
    def on_policy(self) -> bool:
        return True


#: what :func:`derive` returns for the on-policy rules (the name the trainer's modules use)
TrainSettings = OnPolicySettings
