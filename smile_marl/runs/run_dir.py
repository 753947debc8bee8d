"""A run dir: what it holds and how a run opens it.

A run dir belongs to one run of ``smile-train``. This module owns its rules:

* **One writer**, by :func:`~smile_marl.runs.lock.lock` (and its lease across hosts).
* **Nothing is overwritten.** :func:`run_files` lists the files a run writes; a fresh run into a
  run dir that holds any of them is refused, unless ``overwrite=true`` moves them aside with
  :func:`move_aside` into ``replaced/<date-time>/``, never deleting them.
* **Nothing outside the run dir.** Every file of a run dir is opened, written and moved through
  :mod:`smile_marl.runs.safe_files`: no symlink followed, regular files only, bounded reads,
  atomic writes; ``replaced/`` is walked without following a symlink.
* **A resume is the same run** (:func:`~smile_marl.runs.run_config.resume_changes`), and a
  finished run stays finished until an extension's first checkpoint (:class:`OpenedRun`).
"""

from __future__ import annotations

import datetime
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from smile_marl.runs import safe_files as sf
from smile_marl.runs.legacy import checkpoint_legacy_reason, legacy_reason, refusal
from smile_marl.runs.lock import RunLock, lock
from smile_marl.runs.provenance import record_provenance
from smile_marl.runs.run_config import NEUTRAL_KEYS, read_config, resume_changes, write_config

__all__ = [
    "REPLACED",
    "RUN_FILES",
    "OpenedRun",
    "check_run_dir_path",
    "default_run_dir",
    "move_aside",
    "open_run",
    "replaced_folder",
    "run_files",
]

# What a run writes into its dir (a fresh run refuses a dir holding any of them).
RUN_FILES = (
    "replay",
    "config.yaml",
    "metrics.csv",
    "evals.jsonl",
    "eval.json",
    "provenance.jsonl",
    "checkpoint.pt",
    "checkpoint.pt.tmp",
    "learning_curve.png",
    "tensorboard",
    "wandb",
)
REPLACED = "replaced"  # overwrite=true moves old files to <run_dir>/replaced/<date-time>/


def run_files(run_dir: str | Path) -> list[str]:
    """The run files ``run_dir`` holds, by name (empty: a new or empty run dir)."""
    run_dir = Path(run_dir)
    return [name for name in RUN_FILES if sf.lexists(run_dir / name)]


@contextmanager
def replaced_folder(d: sf.SafeDir) -> Iterator[tuple[str, sf.SafeDir]]:
    """A folder made fresh in the run dir ``d``'s ``replaced/`` (``<date-time>``, or
    ``<date-time>-<n>`` if taken), opened: its name and the folder. ``replaced`` must be a real
    folder of the run dir (a symlink there is refused)."""
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    with d.subdir(REPLACED, create=True) as replaced:
        n, name = 1, stamp
        while True:
            try:
                os.mkdir(name, 0o777, dir_fd=replaced.fd)
                break
            except FileExistsError:
                n += 1
                name = f"{stamp}-{n}"
        with replaced.subdir(name) as dest:
            yield name, dest


def move_aside(run_dir: str | Path, names: list[str]) -> Path:
    """Move ``names`` from ``run_dir`` into ``run_dir/replaced/<date-time>/`` (a folder made
    fresh; ``replaced`` must be a real folder of the run dir: a symlink there is refused);
    returns it."""
    run_dir = Path(run_dir)
    try:
        with sf.open_dir(run_dir) as d, replaced_folder(d) as (name, dest):
            for item in names:
                d.move_to(item, dest)
            dest.sync()
            d.sync()
    except sf.UnsafeFile as err:
        raise ValueError(f"config run_dir: cannot move old files aside: {err}") from None
    return run_dir / REPLACED / name


@dataclass
class OpenedRun:
    """A run dir ready for its one writer: :func:`open_run`'s result."""

    run_dir: Path
    checkpoint_path: Path
    resolved: dict[str, Any]  # the run's config, resolved (what config.yaml holds)
    lock: RunLock
    checkpoint: dict[str, Any] | None  # resume: the checkpoint, safely loaded and checked
    extends: bool = False  # resume: a finished run to a larger total_frames
    completed: dict[str, Any] | None = None  # a finished run: its eval.json (nothing to train)

    def begin_extension(self) -> None:
        """An extension has written its first checkpoint (at the larger ``total_frames``): the
        finished budget's ``eval.json``, curve and ``config.yaml`` move to ``replaced/`` and the
        new config is written. Until then the finished run is intact: an extension that fails
        while building, or is killed before its first checkpoint, leaves it as it was."""
        if not self.extends:
            return
        self.lock.check()
        names = ("eval.json", "learning_curve.png", "config.yaml")
        move_aside(self.run_dir, [n for n in names if sf.lexists(self.run_dir / n)])
        write_config(self.run_dir / "config.yaml", self.resolved)
        self.extends = False

    def write_config(self) -> None:
        """Write ``config.yaml`` for a fresh run, and the provenance of this start or resume
        (:func:`record_provenance`). The trainer calls it when everything is built, right
        before its first checkpoint, so that a run dir holding a config holds a checkpoint too
        (but for a kill in those milliseconds)."""
        self.lock.check()
        if self.checkpoint is None:
            write_config(self.run_dir / "config.yaml", self.resolved)
            record_provenance(self.run_dir, event="start", frames=0)
        else:
            record_provenance(self.run_dir, event="resume", frames=self.checkpoint["frames"])

    def open_logger(self, s: Any, *, resume_from: int | None, extra: tuple[str, ...] = ()) -> Any:
        """After the first checkpoint: :meth:`write_config`, then the run's
        :class:`~smile_marl.runs.metrics.MetricLogger` with the ``extra`` metrics of its rule
        and DoI method (on a resume, its rows after iteration ``resume_from`` dropped). A run
        dir holding a config or metrics thus always holds a checkpoint, and a checkpoint alone
        (a kill in between) resumes: it carries the config."""
        from smile_marl.runs.metrics import MetricLogger

        self.write_config()
        logger = MetricLogger(
            self.run_dir, s.logger, run_name=self.run_dir.name, config=self.resolved,
            resume=s.resume, guard=self.lock.check, extra=extra,
        )  # fmt: skip
        if resume_from is not None:
            logger.truncate(resume_from)
        return logger


def default_run_dir(s: Any) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    return Path("runs").resolve() / f"{s.env_name}__{s.method}__{s.seed}__{stamp}"


def open_run(cfg: Any, s: Any) -> OpenedRun:
    """Make or reopen the run dir of ``cfg`` (``s``: its TrainSettings) for the calling process.

    Takes the run dir's lock first, then checks, before anything is written:

    * a fresh run (``resume=false``): the dir holds no run file, or ``overwrite=true`` moves them
      to ``replaced/<date-time>/`` (``config.yaml`` is written by :meth:`OpenedRun.write_config`);
    * ``resume=true``: a checkpoint that loads safely, a ``config.yaml``, and no change of
      setting (:func:`resume_changes`) against either; a finished run (``eval.json``) only with a
      larger ``total_frames``, its ``eval.json``, curve and old ``config.yaml`` then moved aside.

    Every refusal is a ValueError naming the run dir, the files or the keys, and the lock is
    released again.
    """
    from omegaconf import OmegaConf

    from smile_marl.runs.checkpoint import load_checkpoint

    resolved = OmegaConf.to_container(cfg, resolve=True) if OmegaConf.is_config(cfg) else cfg
    assert isinstance(resolved, dict)
    # absolute, but not resolved: a run dir that is itself a symlink is refused, not followed
    run_dir = (
        Path(os.path.abspath(Path(str(cfg["run_dir"])).expanduser())) if cfg["run_dir"] else None
    )
    run_dir = run_dir or default_run_dir(s)
    check_run_dir_path(run_dir)
    held = lock(run_dir)
    extends, completed = False, None
    try:
        ckpt_path = run_dir / "checkpoint.pt"
        present = run_files(run_dir)
        checkpoint = None
        if s.resume:
            checkpoint, extends, completed = _check_resume(
                run_dir, ckpt_path, resolved, load_checkpoint
            )
        elif present:
            if not s.overwrite:
                raise ValueError(
                    f"config run_dir: {run_dir} already holds a run ({', '.join(present)}); "
                    "pass resume=true to continue it, overwrite=true to move its files to "
                    f"{REPLACED}/<date-time>/ there and start afresh, or choose another run_dir"
                )
            move_aside(run_dir, present)
    except BaseException:
        held.release()
        raise
    return OpenedRun(run_dir, ckpt_path, resolved, held, checkpoint, extends, completed)


def check_run_dir_path(run_dir: Path) -> None:
    """Make the run dir if missing; a ValueError if it is not a writable folder of its own (a
    file, a symlink to one)."""
    if run_dir.is_symlink():
        raise ValueError(
            f"config run_dir: {run_dir} is a symbolic link (never followed: a run dir is a "
            "folder of its own); name the folder it points to"
        )
    if sf.lexists(run_dir) and not run_dir.is_dir():
        raise ValueError(f"config run_dir: {run_dir} exists and is not a folder")
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        sf.open_dir(run_dir).close()
    except sf.UnsafeFile as err:
        raise ValueError(f"config run_dir: {err}") from None
    except OSError as err:
        raise ValueError(f"config run_dir: cannot make {run_dir} ({err.strerror})") from None
    if not os.access(run_dir, os.W_OK | os.X_OK):
        raise ValueError(f"config run_dir: {run_dir} is not writable")


def _describe_changes(changes: dict[str, tuple[Any, Any]]) -> str:
    return "; ".join(f"{k}: {a!r} -> {b!r}" for k, (a, b) in changes.items())


def _check_resume(
    run_dir: Path, ckpt_path: Path, resolved: dict[str, Any], load: Any
) -> tuple[dict[str, Any], bool, dict[str, Any] | None]:
    """The checkpoint to resume from, whether the resume extends a finished run, and (a
    finished run whose curve a kill left out, redrawn now) its final evaluation."""
    if not sf.lexists(ckpt_path):
        raise ValueError(f"config resume=true: no checkpoint at {ckpt_path}")
    ck = load(ckpt_path)
    theirs = ck.get("config")
    if not isinstance(theirs, dict):
        raise ValueError(f"checkpoint {str(ckpt_path)!r}: holds no config")
    legacy = checkpoint_legacy_reason(ck)
    if legacy is not None:
        what = f"checkpoint.pt: {legacy}"
        raise ValueError(f"config resume=true: the run in {run_dir} was {refusal(what, run_dir)}")
    config_path = run_dir / "config.yaml"
    # No config.yaml: killed between the first checkpoint and the config; the checkpoint's copy
    # stands for it (and config.yaml is written again).
    saved = read_config(config_path) if config_path.exists() else theirs
    legacy = legacy_reason(saved)
    if legacy is not None:
        what = f"config.yaml: {legacy}"
        raise ValueError(f"config resume=true: the run in {run_dir} was {refusal(what, run_dir)}")
    for what, config in (("config.yaml", saved), ("checkpoint.pt", theirs)):
        changes = resume_changes(config, resolved)
        if changes:
            raise ValueError(
                f"config resume=true: the run in {run_dir} was started with other settings "
                f"({what}): {_describe_changes(changes)}; a resume continues a run with its own "
                "settings (only total_frames may grow, and "
                f"{', '.join(NEUTRAL_KEYS)} may change): start a new run_dir to change them"
            )
    want = resolved.get("total_frames")
    if sf.lexists(run_dir / "eval.json") and want == saved.get("total_frames"):
        if not sf.lexists(run_dir / "learning_curve.png"):  # a kill between the two
            from smile_marl.runs.results import plot_learning_curve, read_final

            completed = read_final(run_dir)
            plot_learning_curve(run_dir)
            return ck, False, completed
        raise ValueError(
            f"config resume=true: the run in {run_dir} is finished (eval.json); nothing to "
            "resume; raise total_frames to extend it"
        )
    # extending: the finished budget's files move aside at the extension's first checkpoint
    extends = want != saved.get("total_frames") and sf.lexists(run_dir / "eval.json")
    if want != saved.get("total_frames") and not extends:  # a partial run to a larger budget
        move_aside(run_dir, [n for n in ("learning_curve.png", "config.yaml")
                             if sf.lexists(run_dir / n)])  # fmt: skip
        write_config(config_path, resolved)
    elif not sf.lexists(config_path):
        write_config(config_path, resolved)
    return ck, extends, None
