"""The learning rules ``smile-train`` can run, by name (``algo=<name>`` sets ``algo.loss``).

A :class:`LearningRule` is a name and a ``prepare(cfg, settings)`` that validates the rule's own
config group and returns ``start(opened)``, which trains in the opened run dir and returns the
final evaluation's summary. ``prepare`` runs before the run dir is opened, so that a config error
never touches it. Built in:

=============  ========================================================  ================
name           what                                                      views
=============  ========================================================  ================
``ppo``        PPO (TorchRL's ``ClipPPOLoss``), :mod:`.on_policy`         joints, robot
``a2c``        A2C (TorchRL's ``A2CLoss``), :mod:`.on_policy`             joints, robot
``reinforce``  REINFORCE (TorchRL's ``ReinforceLoss``), :mod:`.on_policy` joints, robot
``happo``      HAPPO: agents updated in turn, :mod:`.happo`               joints
``cem``        the cross-entropy method, :mod:`.cem`                     robot
``ddpg``       DDPG (TorchRL's ``DDPGLoss``), :mod:`.ddpg`                robot
``td3``        TD3 (TorchRL's ``TD3Loss``), :mod:`.td3`                   robot
``sac``        SAC (TorchRL's ``SACLoss``), :mod:`.sac`                   robot
``matd3``      MATD3, one actor per joint, :mod:`.matd3`                 joints
``masac``      MASAC, one actor per joint, :mod:`.masac`                 joints
=============  ========================================================  ================

Each rule declares the schema of its config group (:mod:`smile_marl.algos.rule_configs`, a
dataclass of :mod:`smile_marl.algos.schema`): :func:`register_rule` stores it with Hydra's
ConfigStore as ``algo/schema/<name>``, so that a group ``configs/algo/<name>.yaml`` of yours
starts from it (``defaults: [schema/<name>@_here_, _self_]``) and sets only what differs, and
``smile-train`` checks ``algo.*`` against it (keys, types, bounds, did-you-mean). Add your own::

    from dataclasses import dataclass, field
    from smile_marl.algos.rule_configs import RuleConfig
    from smile_marl.algos.rules import LearningRule, register_rule
    from smile_marl.algos.schema import setting

    @dataclass(kw_only=True)
    class MySettings:
        step_size: float = setting(0.02, low=0.0, open_low=True)

    @dataclass(kw_only=True)
    class MyConfig(RuleConfig):
        loss: str = "my_rule"
        my_rule: MySettings = field(default_factory=MySettings)

    register_rule(LearningRule("my_rule", prepare=my_prepare, schema=MyConfig))

A loss for the on-policy loop (collection, GAE, minibatches, the DoI hooks) is
:func:`register_on_policy_loss`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from smile_marl.algos.rule_configs import (
    CEMConfig,
    DDPGConfig,
    HAPPOConfig,
    MASACConfig,
    MATD3Config,
    OnPolicyConfig,
    RuleConfig,
    SACConfig,
    TD3Config,
)
from smile_marl.algos.schema import store
from smile_marl.runs.metrics import check_metric_names

__all__ = ["LearningRule", "get_rule", "register_on_policy_loss", "register_rule", "rule_names"]


@dataclass(frozen=True)
class LearningRule:
    """One learning rule: ``prepare(cfg, s)`` → ``start(opened) -> summary``.

    Attributes:
        name: what ``algo.loss`` names it by.
        prepare: validates the rule's settings from the composed config ``cfg`` (``s`` is the
            validated :class:`~smile_marl.algos.config.TrainSettings`) and returns ``start``;
            raises ValueError naming the key for a bad setting.
        views: the ``env.view`` values it trains on.
        description: a few words for messages (``"a baseline for the whole robot"``).
        acting_policy: its checkpoint holds the TorchRL policy that
            :func:`~smile_marl.algos.trained.load_trained` and ``smile-explain`` read.
        schema: the dataclass of its config group (a
            :class:`~smile_marl.algos.rule_configs.RuleConfig`); ``s.algo`` is its instance.
        build_loss: for a rule of the on-policy loop (its schema an
            :class:`~smile_marl.algos.rule_configs.OnPolicyConfig`): ``build(policy, critic,
            ppo_cls, settings)`` → the TorchRL ``LossModule``.
        metrics: the rule's own metrics, ``<name>/<metric>``, columns of ``metrics.csv`` after
            the shared ones (its rows may hold them).
        build_acting: for a rule with an acting policy outside the on-policy loop:
            ``build(settings, env)`` (``env`` a one-robot
            :class:`~smile_marl.envs.batched.BatchedJointsEnv`) → ``(policy, coordination,
            head)``, the modules as its trainer builds them: ``policy`` the checkpoint's
            ``"policy"``, ``head(enhanced)`` the deterministic action. None: the on-policy
            loop's (:func:`~smile_marl.algos.build.build_modules`).
        policy_update: for a rule of the on-policy loop whose update is not PPO's epochs of
            minibatches: ``make(loss=, coord=, actor_params=, critic_params=, s=,
            generator=, head=)`` → an updater (``updater(data)`` → per-minibatch statistics as
            :func:`~smile_marl.algos.on_policy.minibatch_update`'s, ``optimizers``,
            ``components``): HAPPO's. None: :func:`~smile_marl.algos.on_policy.minibatch_update`.
    """

    name: str
    prepare: Callable[[Any, Any], Callable[[Any], dict[str, Any]]]
    views: tuple[str, ...] = ("joints", "robot")
    description: str = ""
    acting_policy: bool = True
    schema: type = RuleConfig
    build_loss: Callable[[Any, Any, type, Any], Any] | None = None
    metrics: tuple[str, ...] = ()
    build_acting: Callable[[Any, Any], tuple[Any, Any, Any]] | None = None
    policy_update: Callable[..., Any] | None = None

    @property
    def on_policy(self) -> bool:
        """It trains in the on-policy loop (its group is an ``OnPolicyConfig``)."""
        return issubclass(self.schema, OnPolicyConfig)


_RULES: dict[str, LearningRule] = {}


def register_rule(rule: LearningRule, *, replace: bool = False) -> None:
    """Make ``rule`` available as ``algo.loss=<rule.name>``.

    Raises:
        ValueError: the name is taken (pass ``replace=True`` to replace it), is not an
            identifier, or ``views`` is empty or names an unknown view.
    """
    if not isinstance(rule, LearningRule):
        raise ValueError(f"expected a LearningRule, got {type(rule).__name__}")
    if not rule.name.isidentifier():
        raise ValueError(f"learning rule name must be an identifier, got {rule.name!r}")
    if not rule.views or not set(rule.views) <= {"joints", "robot"}:
        raise ValueError(f"learning rule {rule.name!r}: views must be joints and/or robot")
    if rule.name in _RULES and not replace:
        raise ValueError(
            f"learning rule {rule.name!r} is already registered; pass replace=True to replace it"
        )
    if not (isinstance(rule.schema, type) and issubclass(rule.schema, RuleConfig)):
        raise ValueError(
            f"learning rule {rule.name!r}: schema must be a RuleConfig dataclass, got "
            f"{rule.schema!r}"
        )
    check_metric_names(rule.metrics, namespace=f"{rule.name}/", who=f"learning rule {rule.name!r}")
    if rule.on_policy and not callable(rule.build_loss):
        raise ValueError(
            f"learning rule {rule.name!r}: an on-policy rule needs build_loss, got "
            f"{rule.build_loss!r}"
        )
    store("algo", rule.name, rule.schema, loss=rule.name)
    _RULES[rule.name] = rule


def get_rule(name: str) -> LearningRule:
    """The rule registered as ``name``; ValueError listing the registered ones otherwise."""
    try:
        return _RULES[name]
    except (KeyError, TypeError):
        raise ValueError(
            f"config algo.loss: expected one of {rule_names()}, got {name!r}"
        ) from None


def rule_names() -> list[str]:
    """The registered rules' names, built-in ones first."""
    return list(_RULES)


def register_on_policy_loss(
    name: str,
    build: Callable[[Any, Any, type, Any], Any],
    *,
    schema: type = OnPolicyConfig,
    replace: bool = False,
    policy_update: Callable[..., Any] | None = None,
) -> None:
    """A TorchRL loss trained by the on-policy loop (collection, GAE, minibatch updates, the DoI
    hooks, checkpoints) as ``algo.loss=<name>``. ``build(policy, critic, ppo_cls, settings)``
    returns the ``LossModule`` (``ppo_cls``: ``IPPOLoss`` or ``MAPPOLoss``, by the critic);
    its keys are then set to the agent group's, and GAE is its value estimator. Its group is
    ``schema`` (an :class:`~smile_marl.algos.rule_configs.OnPolicyConfig`, stored as
    ``algo/schema/<name>``); ``policy_update`` replaces PPO's minibatch update
    (:attr:`LearningRule.policy_update`)."""
    if not callable(build):
        raise ValueError(f"on-policy loss {name!r}: build must be callable, got {build!r}")
    if not (isinstance(schema, type) and issubclass(schema, OnPolicyConfig)):
        raise ValueError(f"on-policy loss {name!r}: schema must be an OnPolicyConfig dataclass")
    rule = LearningRule(
        name,
        _on_policy,
        description="TorchRL's loss",
        schema=schema,
        build_loss=build,
        policy_update=policy_update,
    )
    register_rule(rule, replace=replace)


# -- the built-in rules --------------------------------------------------------------------------
def _on_policy(cfg: Any, s: Any) -> Callable[[Any], dict[str, Any]]:
    from smile_marl.algos.on_policy import run_on_policy

    return lambda opened: run_on_policy(opened, s)


def _cem(cfg: Any, s: Any) -> Callable[[Any], dict[str, Any]]:
    from smile_marl.algos.cem import run_cem

    return lambda opened: run_cem(opened, s, s.algo.cem)


def _ddpg(cfg: Any, s: Any) -> Callable[[Any], dict[str, Any]]:
    from smile_marl.algos.ddpg import run_ddpg

    return lambda opened: run_ddpg(opened, s, s.algo.ddpg)


def _td3(cfg: Any, s: Any) -> Callable[[Any], dict[str, Any]]:
    from smile_marl.algos.td3 import run_td3

    return lambda opened: run_td3(opened, s, s.algo.td3)


def _sac(cfg: Any, s: Any) -> Callable[[Any], dict[str, Any]]:
    from smile_marl.algos.sac import run_sac

    return lambda opened: run_sac(opened, s, s.algo.sac)


def _matd3(cfg: Any, s: Any) -> Callable[[Any], dict[str, Any]]:
    from smile_marl.algos.matd3 import run_matd3

    return lambda opened: run_matd3(opened, s, s.algo.matd3)


def _masac(cfg: Any, s: Any) -> Callable[[Any], dict[str, Any]]:
    from smile_marl.algos.masac import run_masac

    return lambda opened: run_masac(opened, s, s.algo.masac)


def _torchrl_loss(name: str) -> Callable[[Any, Any, type, Any], Any]:
    """The builder of a shipped on-policy loss (:mod:`smile_marl.algos.ppo`), imported when a
    run builds it (torch is not imported to register it)."""

    def build(policy: Any, critic: Any, ppo_cls: type, s: Any) -> Any:
        from smile_marl.algos import ppo

        return getattr(ppo, f"{name}_loss")(policy, critic, ppo_cls, s)

    build.__name__ = f"{name}_loss"
    return build


def _happo_update(**kwargs: Any) -> Any:
    from smile_marl.algos.happo import HAPPOUpdate

    return HAPPOUpdate(**kwargs)


for _name in ("ppo", "a2c", "reinforce"):
    register_on_policy_loss(_name, _torchrl_loss(_name))
register_rule(LearningRule("happo", _on_policy, ("joints",), "heterogeneous-agent PPO",
                           schema=HAPPOConfig, build_loss=_torchrl_loss("ppo"),
                           policy_update=_happo_update))  # fmt: skip
_WHOLE_ROBOT = "a baseline for the whole robot"
register_rule(LearningRule("cem", _cem, ("robot",), _WHOLE_ROBOT, acting_policy=False,
                           schema=CEMConfig))  # fmt: skip
register_rule(LearningRule("ddpg", _ddpg, ("robot",), _WHOLE_ROBOT, acting_policy=False,
                           schema=DDPGConfig))  # fmt: skip
register_rule(LearningRule("td3", _td3, ("robot",), _WHOLE_ROBOT, acting_policy=False,
                           schema=TD3Config))  # fmt: skip
register_rule(LearningRule("sac", _sac, ("robot",), _WHOLE_ROBOT, acting_policy=False,
                           schema=SACConfig,
                           metrics=("sac/alpha", "sac/alpha_loss")))  # fmt: skip


def _acting(rule: str) -> Callable[[Any, Any], tuple[Any, Any, Any]]:
    """The acting modules of a per-joint off-policy rule, imported when a run is loaded."""

    def build(s: Any, env: Any) -> tuple[Any, Any, Any]:
        import importlib

        return importlib.import_module(f"smile_marl.algos.{rule}").acting_modules(s, env)

    return build


_PER_JOINT = "one actor per joint with the coordination graph"
register_rule(LearningRule("matd3", _matd3, ("joints",), _PER_JOINT, schema=MATD3Config,
                           build_acting=_acting("matd3")))  # fmt: skip
register_rule(LearningRule("masac", _masac, ("joints",), _PER_JOINT, schema=MASACConfig,
                           metrics=("masac/alpha", "masac/alpha_loss"),
                           build_acting=_acting("masac")))  # fmt: skip
