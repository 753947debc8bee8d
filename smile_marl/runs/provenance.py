"""What ran each segment of a run: ``provenance.jsonl``, one line per start or resume.

A 1M-frame run reproduces bit for bit only on the same versions, so each line records the
commit of the source that ran and the versions of the packages its numbers depend on.
"""

from __future__ import annotations

import datetime
import json
import os
import socket
from pathlib import Path

from smile_marl.runs import safe_files as sf

__all__ = ["PROVENANCE", "VERSIONED", "record_provenance", "source_commit"]

PROVENANCE = "provenance.jsonl"
VERSIONED = ("torch", "torchrl", "tensordict", "mujoco", "numpy", "gymnasium", "pettingzoo")


def source_commit() -> str | None:
    """The git commit of the smile_marl source that runs (``None`` outside a git checkout);
    ``SMILE_COMMIT`` stands in where the checkout has no git metadata. A checkout with
    uncommitted changes to tracked files gets ``+dirty``."""
    import subprocess

    src = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(
            ["git", "-C", str(src), "rev-parse", "HEAD"],
            capture_output=True, text=True, timeout=10, check=True,
        ).stdout.strip()  # fmt: skip
        dirty = subprocess.run(
            ["git", "-C", str(src), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True, text=True, timeout=10, check=True,
        ).stdout.strip()  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return os.environ.get("SMILE_COMMIT") or None
    return head + ("+dirty" if dirty else "")


def record_provenance(run_dir: Path, *, event: str, frames: int) -> None:
    """Append what runs this segment of the run (a start or a resume) to ``provenance.jsonl``:
    the commit, the versions of the packages its numbers depend on, Python, host and time."""
    import platform
    from importlib import metadata

    from smile_marl.version import __version__

    versions = {}
    for name in VERSIONED:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    rec = {
        "event": event,
        "frames": frames,
        "time": datetime.datetime.now().isoformat(timespec="seconds"),
        "commit": source_commit(),
        "smile_marl": __version__,
        "versions": versions,
        "python": platform.python_version(),
        "host": socket.gethostname(),
        "pid": os.getpid(),
    }
    sf.append_text(run_dir / PROVENANCE, json.dumps(rec) + "\n")
