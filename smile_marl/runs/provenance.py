"""What ran each segment of a run: ``provenance.jsonl``, one line per start or resume.

A 1M-frame run reproduces bit for bit only on the same versions, so each line records the
commit of the source that ran and the versions of the packages its numbers depend on; and only
on the same kind of processor (the same commit and versions give other numbers on another CPU:
its vector kernels round differently), so it records the CPU's model and the vector capability
torch dispatches to.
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


def cpu_description() -> dict[str, str | None]:
    """``model``: the first ``model name`` of ``/proc/cpuinfo`` (Linux; ``platform.processor()``
    elsewhere); ``capability``: torch's CPU kernel dispatch (``"AVX2"``, ``"AVX512"``, …) when
    torch is loaded, else ``None``."""
    import platform
    import sys

    model = None
    try:
        with open("/proc/cpuinfo", "rb") as f:
            for line in f.read(1 << 20).decode(errors="replace").splitlines():
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()[:200]
                    break
    except OSError:
        pass
    capability = None
    torch = sys.modules.get("torch")
    if torch is not None:
        try:
            capability = str(torch.backends.cpu.get_cpu_capability())
        except (AttributeError, RuntimeError):
            capability = None
    return {"model": model or platform.processor() or None, "capability": capability}


def record_provenance(run_dir: Path, *, event: str, frames: int) -> None:
    """Append what runs this segment of the run (a start or a resume) to ``provenance.jsonl``:
    the commit, the versions of the packages its numbers depend on, the CPU
    (:func:`cpu_description`), Python, host and time."""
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
        "cpu": cpu_description(),
        "python": platform.python_version(),
        "host": socket.gethostname(),
        "pid": os.getpid(),
    }
    sf.append_text(run_dir / PROVENANCE, json.dumps(rec) + "\n")
