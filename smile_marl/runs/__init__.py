"""Run dirs: what a run of ``smile-train`` writes, who may write it, and how it is read back.

This layer sits below the learning rules (:mod:`smile_marl.algos`) and the tools that drive or
read runs (:mod:`smile_marl.experiments`, :mod:`smile_marl.study`, :mod:`smile_marl.explain`),
and imports none of them. Its modules, one concept each:

=====================  ==========================================================================
module                 what it holds
=====================  ==========================================================================
:mod:`.safe_files`     files of a folder someone else may write: no symlink followed, regular
                       files only, bounded reads, atomic writes
:mod:`.safe_yaml`      plain YAML with limits (no alias, bounded depth and size)
:mod:`.processes`      a process proven to be the one that wrote a record (host, boot, start time)
:mod:`.lease`          the run dir's lease across hosts (a heartbeat; fencing of every write)
:mod:`.lock`           one writer per run dir (``flock`` + lease), handed from ``smile-grid`` down
:mod:`.run_config`     ``config.yaml``: read as plain data, written atomically, compared on resume
:mod:`.run_dir`        what a run dir holds; opening it for a fresh run, a resume, an extension
:mod:`.checkpoint`     checkpoints that load without running code
:mod:`.metrics`        ``metrics.csv`` (+ TensorBoard, wandb) and ``evals.jsonl``
:mod:`.results`        the final evaluation (``eval.json``) and the learning curve
:mod:`.provenance`     ``provenance.jsonl``: commit and versions of each start and resume
:mod:`.legacy`         what marks a config as written by smile_marl 0.1, and its 0.2 form
:mod:`.upgrade`        ``smile-upgrade``: run dirs written by smile_marl 0.1 brought to 0.2
=====================  ==========================================================================

The names below are this layer's public API (``from smile_marl import runs``).
"""

from __future__ import annotations

from smile_marl.runs.checkpoint import load_checkpoint, save_checkpoint
from smile_marl.runs.lock import LOCK_FD_ENV, LOCK_FILE, RunLock, holder, lock, try_lock
from smile_marl.runs.provenance import PROVENANCE, record_provenance, source_commit
from smile_marl.runs.results import read_final
from smile_marl.runs.run_config import NEUTRAL_KEYS, read_config, resume_changes, write_config
from smile_marl.runs.run_dir import (
    REPLACED,
    RUN_FILES,
    OpenedRun,
    check_run_dir_path,
    move_aside,
    open_run,
    run_files,
)

__all__ = [
    "LOCK_FD_ENV",
    "LOCK_FILE",
    "NEUTRAL_KEYS",
    "PROVENANCE",
    "REPLACED",
    "RUN_FILES",
    "OpenedRun",
    "RunLock",
    "check_run_dir_path",
    "holder",
    "load_checkpoint",
    "lock",
    "move_aside",
    "open_run",
    "read_config",
    "read_final",
    "record_provenance",
    "resume_changes",
    "run_files",
    "save_checkpoint",
    "source_commit",
    "try_lock",
    "write_config",
]
