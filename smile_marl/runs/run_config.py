"""A run dir's ``config.yaml``: read as plain data, written atomically, compared on a resume.

* **Plain data only.** :func:`read_config` reads it with ``yaml.safe_load``: no tags, no
  interpolation, nothing instantiated, no alias expanded (:mod:`smile_marl.runs.safe_yaml`), at
  most :data:`MAX_CONFIG` bytes, never through a symlink.
* **A resume is the same run.** :func:`resume_changes` lists every setting a resume changes other
  than extending ``total_frames`` and the settings that cannot change results
  (:data:`NEUTRAL_KEYS`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from smile_marl.runs import safe_files as sf

__all__ = ["MAX_CONFIG", "NEUTRAL_KEYS", "flatten", "read_config", "resume_changes", "write_config"]

MAX_CONFIG = 1024 * 1024  # bytes: the largest config.yaml read from a run dir
# Top-level settings a resume may change: they do not change what the run computes.
NEUTRAL_KEYS = (
    "logger", "device", "threads", "progress", "run_dir", "resume", "overwrite",
    "collector.address", "collector.cpus_per_worker",  # where the workers run, not what
)  # fmt: skip


def read_config(path: str | Path, *, sections: bool = True) -> dict[str, Any]:
    """A run dir's ``config.yaml`` as plain data (``yaml.safe_load``); a ValueError naming the
    file for anything that is not a resolved smile-train config (a mapping with ``env``, ``doi``
    and ``algo`` sections, unless ``sections=False``; no ``${…}`` interpolation)."""
    import yaml

    from smile_marl.runs.safe_yaml import load_plain_yaml

    path = Path(path)
    where = f"run config {sf.printable(str(path))!r}"
    try:
        data = load_plain_yaml(sf.read_text(path, limit=MAX_CONFIG), where)
    except FileNotFoundError:
        raise ValueError(f"{where}: no such file") from None
    except sf.UnsafeFile as err:
        raise ValueError(f"{where}: {err.what}") from None
    except (OSError, UnicodeDecodeError) as err:
        raise ValueError(f"{where}: unreadable ({err})") from None
    except yaml.YAMLError as err:
        where = getattr(err, "problem_mark", None)
        at = f" at line {where.line + 1}" if where is not None else ""
        if isinstance(err, yaml.constructor.ConstructorError):
            raise ValueError(
                f"run config {str(path)!r}: not valid YAML{at}: a tag that plain YAML does not "
                f"load ({err.problem}); nothing in it was constructed"
            ) from None
        raise ValueError(f"run config {str(path)!r}: not valid YAML{at}") from None
    if not isinstance(data, dict):
        raise ValueError(
            f"run config {str(path)!r}: expected a mapping of settings, got {type(data).__name__}"
        )
    for section in ("env", "doi", "algo") if sections else ():
        if not isinstance(data.get(section), dict):
            raise ValueError(f"run config {str(path)!r}: missing the {section!r} section")
    for key, value in flatten(data).items():
        if isinstance(value, str) and "${" in value:
            raise ValueError(
                f"run config {str(path)!r}: {key} holds an interpolation ({value!r}); a run "
                "dir's config is resolved plain YAML"
            )
    return data


def write_config(path: str | Path, resolved: dict[str, Any]) -> None:
    """Write the resolved config as YAML atomically (a temporary file renamed over ``path``)."""
    from omegaconf import OmegaConf

    sf.write_atomic(path, OmegaConf.to_yaml(OmegaConf.create(resolved)))


def flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"algo.model.hidden": [64, 64], …}``: every leaf of a nested mapping by its dotted key
    (an empty mapping is a leaf)."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict) and v:
            out.update(flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


_ABSENT = "(absent)"


def resume_changes(saved: dict[str, Any], new: dict[str, Any]) -> dict[str, tuple[Any, Any]]:
    """``{key: (saved, new)}`` for every setting a resume may not change.

    Allowed: ``total_frames`` growing (extending the run), and every key under
    :data:`NEUTRAL_KEYS`. Everything else, keys present on one side only included, must be equal.
    """
    a, b = flatten(saved), flatten(new)
    changes: dict[str, tuple[Any, Any]] = {}
    for key in sorted(a.keys() | b.keys()):
        if key in NEUTRAL_KEYS or key.split(".")[0] in NEUTRAL_KEYS:
            continue
        old, now = a.get(key, _ABSENT), b.get(key, _ABSENT)
        if _same(old, now):
            continue
        if key == "total_frames" and _is_int(old) and _is_int(now) and now > old:
            continue  # extending the run
        changes[key] = (old, now)
    return changes


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return (type(a) is type(b) and a == b) or (_num(a) and _num(b) and a == b)


def _num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)
