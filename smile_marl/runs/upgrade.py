"""``smile-upgrade``: run dirs written by smile_marl 0.1 brought to 0.2's settings.

0.2 reads a run dir's config exactly as written (:mod:`smile_marl.runs.legacy`); a run dir written
by 0.1 is refused by ``smile-train … resume=true`` and ``smile-grid`` in one line naming the
command that upgrades it::

    smile-upgrade RUN_DIR [RUN_DIR …]

which rewrites its ``config.yaml`` and ``checkpoint.pt`` with
:func:`~smile_marl.runs.legacy.upgrade_config`. The files it replaces are kept in
``replaced/<date-time>/`` (hard links: the old files stay whole); the metrics, evaluations and
provenance are left as they are, and the numbers a resumed run computes are those 0.1 would have
computed. Checkpoints of format 1 (older than 0.1.0's safe
format) are not read by 0.2: convert them with 0.1 first.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from smile_marl.runs import safe_files as sf
from smile_marl.runs.checkpoint import load_checkpoint, save_checkpoint
from smile_marl.runs.legacy import (
    COMMAND,
    checkpoint_legacy_reason,
    legacy_reason,
    upgrade_checkpoint,
    upgrade_config,
)
from smile_marl.runs.lock import lock
from smile_marl.runs.run_config import read_config, write_config
from smile_marl.runs.run_dir import replaced_folder

__all__ = ["main", "upgrade_run"]


def upgrade_run(run_dir: str | Path) -> list[str]:
    """Upgrade the run dir's ``config.yaml`` and ``checkpoint.pt`` in place (the old files kept
    in ``replaced/<date-time>/``); returns the names of the files rewritten (empty: already
    0.2's). Holds the run dir's lock meanwhile; a ValueError naming the run dir or file for
    anything else (a run in use, no run there, a malformed file)."""
    run_dir = Path(os.path.abspath(Path(run_dir).expanduser()))
    if not run_dir.is_dir() or run_dir.is_symlink():
        raise ValueError(f"run dir {sf.printable(str(run_dir))!r}: not a folder")
    config_path, ckpt_path = run_dir / "config.yaml", run_dir / "checkpoint.pt"
    if not sf.lexists(config_path) and not sf.lexists(ckpt_path):
        raise ValueError(
            f"run dir {sf.printable(str(run_dir))!r}: holds no run (no config.yaml, no "
            "checkpoint.pt)"
        )
    held = lock(run_dir)
    try:
        config = read_config(config_path) if sf.lexists(config_path) else None
        ckpt = load_checkpoint(ckpt_path) if sf.lexists(ckpt_path) else None
        if ckpt is not None and not isinstance(ckpt.get("config"), dict):
            raise ValueError(f"checkpoint {str(ckpt_path)!r}: holds no config")
        todo = []
        if config is not None and legacy_reason(config) is not None:
            todo.append("config.yaml")
        if ckpt is not None and checkpoint_legacy_reason(ckpt) is not None:
            todo.append("checkpoint.pt")
        if not todo:
            return []
        with sf.open_dir(run_dir) as d, replaced_folder(d) as (_, dest):
            for item in todo:  # the old file stays whole under replaced/ (one more link)
                os.link(item, item, src_dir_fd=d.fd, dst_dir_fd=dest.fd, follow_symlinks=False)
            dest.sync()
        if "checkpoint.pt" in todo:
            assert ckpt is not None
            save_checkpoint(upgrade_checkpoint(ckpt), ckpt_path)
        if "config.yaml" in todo:
            assert config is not None
            write_config(config_path, upgrade_config(config))
        return todo
    finally:
        held.release()


def main(argv: list[str] | None = None) -> None:
    """``smile-upgrade RUN_DIR [RUN_DIR …]``."""
    from smile_marl.errors import exit_on_user_error

    ap = argparse.ArgumentParser(
        prog=COMMAND,
        description="Bring run dirs written by smile_marl 0.1 to 0.2's settings (config.yaml and "
        "checkpoint.pt rewritten; the old files kept in RUN_DIR/replaced/<date-time>/).",
    )
    ap.add_argument("run_dirs", nargs="+", metavar="RUN_DIR")
    args = ap.parse_args(argv)
    with exit_on_user_error(COMMAND):
        for run_dir in args.run_dirs:
            done = upgrade_run(run_dir)
            what = f"upgraded {', '.join(done)}" if done else "already 0.2's settings"
            print(f"{run_dir}: {what}")


if __name__ == "__main__":
    main()
