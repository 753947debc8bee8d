"""The schemas of a ``smile-train`` config's run-level sections: the top-level keys, ``env``,
``doi``, ``logger`` and ``collector`` (the ``algo`` group is the learning rule's own:
:mod:`smile_marl.algos.rule_configs`).

Each is a dataclass of :mod:`smile_marl.algos.schema`; :func:`smile_marl.algos.config.derive`
validates a composed config against them (keys, types, bounds, did-you-mean), then checks what
spans sections (a registered robot and DoI method, the view against the method, a logger's
package). ``env.kwargs`` are the robot's own arguments (checked by the env) and ``doi.kwargs``
the method's (checked by its config dataclass, :func:`doi_kwargs_fields`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from smile_marl.algos.schema import MISSING, setting

__all__ = [
    "COLLECTORS",
    "DEVICES",
    "LOGGERS",
    "MAX_FRAMES",
    "ROBOT_GIVEN",
    "SEED_MAX",
    "CollectorConfig",
    "DoIConfig",
    "EnvConfig",
    "LoggerConfig",
    "TopConfig",
    "doi_kwargs_fields",
]

LOGGERS = ("wandb", "tensorboard", "csv", "none")
COLLECTORS = ("local", "ray")
DEVICES = ("auto", "cpu", "cuda")
SEED_MAX = 2**31 - 1
MAX_FRAMES = 10**11  # a larger total_frames is refused: a typo, not a budget
#: fields of a DoI method's config dataclass that the robot gives, never ``doi.kwargs``
ROBOT_GIVEN = ("n_agents", "local_dim", "global_dim", "group", "adjacency")


def _budget(value: int) -> str | None:
    return (
        None if value <= MAX_FRAMES else f"<= {MAX_FRAMES:,} (the largest budget smile-train runs)"
    )


def _threads(value: Any) -> str | None:
    ok = value == "auto" or (isinstance(value, int) and not isinstance(value, bool) and value > 0)
    return None if ok else "'auto' or a positive int"


def _optional_path(value: Any) -> str | None:
    return None if value is None or isinstance(value, str) else "null or a folder"


def _plugins(value: Any) -> str | None:
    ok = isinstance(value, list) and all(isinstance(p, str) and p for p in value)
    return None if ok else "a list of module names or .py paths, e.g. [my_plugin.py]"


@dataclass(kw_only=True)
class TopConfig:
    """The top-level run keys (config.yaml); ``env``, ``algo``, ``doi``, ``logger`` and
    ``collector`` are sections of their own."""

    total_frames: int = setting(
        300_000, low=1, check=_budget, doc="environment steps (robots × steps)"
    )
    seed: int = setting(0, low=0, high=SEED_MAX)
    device: str = setting("auto", choices=DEVICES, doc="where updates run; collection on CPU")
    threads: Any = setting("auto", check=_threads, doc="torch and simulation threads")
    run_dir: Any = setting(None, check=_optional_path, doc="null: runs/<env>__<doi>__<seed>__<t>")
    resume: bool = setting(False, doc="continue the run in run_dir (total_frames may grow)")
    overwrite: bool = setting(False, doc="a fresh run into a used run_dir: old files moved aside")
    progress: bool = setting(True, doc="the progress bar on stderr")
    plugins: Any = setting([], check=_plugins, doc="DoI methods / rules of yours to import")


def _partition(value: Any) -> str | None:
    ok = isinstance(value, str) or (
        isinstance(value, list) and all(isinstance(g, list) for g in value)
    )
    return None if ok else "joints, a MaMuJoCo name (2x3, …) or a list of groups of joint names"


def _kwargs(value: Any) -> str | None:
    return None if isinstance(value, dict) else "a mapping of arguments"


@dataclass(kw_only=True)
class EnvConfig:
    """``env``: the robot."""

    name: str = setting(MISSING, doc="the robot's short name (run dir names)")
    id: str = setting(MISSING, doc="its registered id (smile/HalfCheetahJoints-v0)")
    gamma: float = setting(0.99, low=0.0, open_low=True, high=1.0, doc="discount")
    max_cycles: int = setting(1000, low=1, doc="steps per episode (then truncated)")
    view: str = setting("joints", choices=("joints", "robot"), doc="an agent per joint, or one")
    partition: Any = setting("joints", check=_partition, doc="agents of groups of joints")
    kwargs: Any = setting({}, check=_kwargs, doc="the robot's arguments (checked by the env)")
    xml_file: str | None = setting(None, doc="env=custom: your MJCF file")


@dataclass(kw_only=True)
class DoIConfig:
    """``doi``: the DoI method and its arguments (its config dataclass's fields)."""

    method: str = setting(MISSING, doc="a registered method (smile_marl.coordination)")
    kwargs: Any = setting({}, check=_kwargs, doc="the method's arguments")


@dataclass(kw_only=True)
class LoggerConfig:
    """``logger``: where metrics go besides ``metrics.csv`` (always written)."""

    backend: str = setting("csv", choices=LOGGERS)
    mode: str = setting("offline", choices=("offline", "online", "disabled"), doc="wandb's")
    project: str = setting("smile_marl", doc="wandb's project")


def _address(value: Any) -> str | None:
    ok = value is None or (isinstance(value, str) and value)
    return None if ok else "null (a local Ray) or an address (auto, host:6379)"


@dataclass(kw_only=True)
class CollectorConfig:
    """``collector``: where an on-policy run collects."""

    name: str = setting("local", choices=COLLECTORS)
    workers: int = setting(1, low=1, doc="collector workers (Ray actors)")
    cpus_per_worker: int = setting(1, low=1, doc="Ray CPUs per worker")
    address: Any = setting(None, check=_address, doc="null: a local Ray for the run")


def doi_kwargs_fields(config_cls: type) -> list[str]:
    """The fields of a DoI method's config dataclass that ``doi.kwargs`` may set."""
    return [f.name for f in dataclasses.fields(config_cls) if f.name not in ROBOT_GIVEN]
