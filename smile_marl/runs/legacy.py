"""What marks a run's config as written by smile_marl 0.1, and the same config with 0.2's keys.

0.2 reads a run dir's ``config.yaml`` (and the copy its checkpoint carries) exactly as written: no
key is read at an old place and no absent key stands for a default. This module is the one place
that knows 0.1's layout: :func:`legacy_reason` says why a config is 0.1's (the resume and
``smile-grid`` refuse it in one line naming :data:`COMMAND`), :func:`upgrade_config` moves 0.1's
keys to their 0.2 places (:data:`MOVED`), adds the settings 0.1 left out at the values 0.1 ran
with (:data:`ADDED`), and drops the on-policy keys that ``algo=cem``'s and ``algo=ddpg``'s groups
carried unread. :mod:`smile_marl.runs.upgrade` applies it to run dirs.
"""

from __future__ import annotations

import copy
from typing import Any

__all__ = [
    "ADDED", "COMMAND", "MOVED", "checkpoint_legacy_reason", "legacy_reason", "refusal",
    "upgrade_checkpoint", "upgrade_config",
]  # fmt: skip

COMMAND = "smile-upgrade"
#: 0.1's keys that moved, by their 0.2 place
MOVED: dict[str, str] = {
    "doi.critic": "algo.model.critic",
    "doi.predictor_lr": "algo.predictor_lr",
}
#: settings 0.1 runs could lack, and the value they ran with
ADDED: dict[str, Any] = {
    "plugins": [],
    "collector": {"name": "local"},
    "env.partition": "joints",
    "algo.loss": "ppo",
}
_ON_POLICY_ONLY = "algo.predictor_lr"  # added to the on-policy group (1e-3 before it was a key)
_WHOLE_ROBOT = ("cem", "ddpg")  # their groups carried ppo.yaml's keys, unread, in 0.1
_KEPT = ("loss", "eval", "checkpoint_every")  # the keys of a whole-robot rule's group, and its own


def _has(d: dict[str, Any], key: str) -> bool:
    node: Any = d
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return False
        node = node[part]
    return True


def _pop(d: dict[str, Any], key: str) -> Any:
    *head, last = key.split(".")
    for part in head:
        d = d[part]
    return d.pop(last)


def _put(d: dict[str, Any], key: str, value: Any) -> None:
    *head, last = key.split(".")
    for part in head:
        d = d.setdefault(part, {})
    d[last] = value


def legacy_reason(saved: dict[str, Any]) -> str | None:
    """What marks ``saved`` (a run's resolved config, plain data) as written by 0.1, in a few
    words; None for a config of 0.2, or for what is not a run's config (no ``env``, ``doi`` and
    ``algo`` sections: the reader names what it lacks)."""
    if not all(isinstance(saved.get(s), dict) for s in ("env", "doi", "algo")):
        return None
    moved = [old for old in MOVED if _has(saved, old)]
    if moved:
        return f"{', '.join(moved)} (now {', '.join(MOVED[k] for k in moved)})"
    missing = [key for key in ADDED if not _has(saved, key)]
    algo = saved.get("algo") if isinstance(saved.get("algo"), dict) else {}
    if "frames_per_batch" in algo:
        loss = algo.get("loss", "ppo")
        if loss in _WHOLE_ROBOT:
            return f"algo.loss={loss} with the on-policy keys its group no longer holds"
        if not _has(saved, _ON_POLICY_ONLY):
            missing.append(_ON_POLICY_ONLY)
    if missing:
        return f"no {', '.join(missing)}"
    return None


def upgrade_config(saved: dict[str, Any]) -> dict[str, Any]:
    """``saved`` with 0.2's keys: a new mapping (``saved`` is left as it is)."""
    out = copy.deepcopy(saved)
    for old, new in MOVED.items():
        if _has(out, old):
            value = _pop(out, old)
            _put(out, new, value)  # the old key's value is what the run ran with
    for key, value in ADDED.items():
        if not _has(out, key):
            _put(out, key, copy.deepcopy(value))
    algo = out["algo"]
    if "frames_per_batch" in algo:
        if algo["loss"] in _WHOLE_ROBOT:
            out["algo"] = {k: v for k, v in algo.items() if k in (*_KEPT, algo["loss"])}
        elif not _has(out, _ON_POLICY_ONLY):
            _put(out, _ON_POLICY_ONLY, 1e-3)
    return out


def checkpoint_legacy_reason(ck: dict[str, Any]) -> str | None:
    """What marks a loaded checkpoint as written by 0.1 (beyond its config: CEM counted
    ``generation`` where every rule now counts ``iteration``); None for one of 0.2."""
    if "generation" in ck and "iteration" not in ck:
        return "CEM's generation counter (now iteration)"
    config = ck.get("config")
    return legacy_reason(config) if isinstance(config, dict) else None


def upgrade_checkpoint(ck: dict[str, Any]) -> dict[str, Any]:
    """A loaded checkpoint with 0.2's counter and config (a new mapping)."""
    out = dict(ck)
    if "generation" in out and "iteration" not in out:
        out["iteration"] = out.pop("generation")
    if isinstance(out.get("config"), dict):
        out["config"] = upgrade_config(out["config"])
    return out


def refusal(reason: str, run_dir: Any) -> str:
    """How a reader refuses a 0.1 run dir (after its own prefix): why, and the command."""
    return (
        f"written by smile_marl 0.1 ({reason}); bring it to 0.2's settings with: "
        f"{COMMAND} {run_dir}"
    )
