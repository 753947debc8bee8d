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
``cem``        the cross-entropy method, :mod:`.cem`                     robot
``ddpg``       DDPG, :mod:`.ddpg`                                         robot
=============  ========================================================  ================

Add your own with :func:`register_rule` (and a config group ``configs/algo/<name>.yaml`` that
sets ``algo.loss: <name>``)::

    from smile_marl.algos.rules import LearningRule, register_rule

    register_rule(LearningRule("my_rule", prepare=my_prepare, views=("joints",)))
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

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
    """

    name: str
    prepare: Callable[[Any, Any], Callable[[Any], dict[str, Any]]]
    views: tuple[str, ...] = ("joints", "robot")
    description: str = ""
    acting_policy: bool = True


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
    name: str, build: Callable[[Any, Any, type, Any], Any], *, replace: bool = False
) -> None:
    """A TorchRL loss trained by the on-policy loop (collection, GAE, minibatch updates, the DoI
    hooks, checkpoints) as ``algo.loss=<name>``. ``build(policy, critic, ppo_cls, settings)``
    returns the ``LossModule`` (``ppo_cls``: ``IPPOLoss`` or ``MAPPOLoss``, by the critic);
    its keys are then set to the agent group's, and GAE is its value estimator."""
    from smile_marl.algos.ppo import ON_POLICY_LOSSES

    if not callable(build):
        raise ValueError(f"on-policy loss {name!r}: build must be callable, got {build!r}")
    register_rule(LearningRule(name, _on_policy, description="TorchRL's loss"), replace=replace)
    ON_POLICY_LOSSES[name] = build


# -- the built-in rules --------------------------------------------------------------------------
def _on_policy(cfg: Any, s: Any) -> Callable[[Any], dict[str, Any]]:
    from smile_marl.algos.on_policy import run_on_policy

    if not s.on_policy:
        raise ValueError(
            f"config algo: algo.loss={s.loss} trains in the on-policy loop, whose settings "
            "(algo.num_envs, algo.frames_per_batch, algo.lr, algo.model, …) the composed algo "
            "group lacks; start the group from ppo.yaml (defaults: [ppo, _self_])"
        )

    return lambda opened: run_on_policy(opened, s)


def _cem(cfg: Any, s: Any) -> Callable[[Any], dict[str, Any]]:
    from smile_marl.algos.cem import cem_settings, run_cem

    c = cem_settings(cfg)
    return lambda opened: run_cem(opened, s, c)


def _ddpg(cfg: Any, s: Any) -> Callable[[Any], dict[str, Any]]:
    from smile_marl.algos.ddpg import ddpg_settings, run_ddpg

    d = ddpg_settings(cfg)
    return lambda opened: run_ddpg(opened, s, d)


for _name in ("ppo", "a2c", "reinforce"):
    register_rule(LearningRule(_name, _on_policy, description="TorchRL's loss"))
_WHOLE_ROBOT = "a baseline for the whole robot"
register_rule(LearningRule("cem", _cem, ("robot",), _WHOLE_ROBOT, acting_policy=False))
register_rule(LearningRule("ddpg", _ddpg, ("robot",), _WHOLE_ROBOT, acting_policy=False))
