"""What several run-dir tests share: the trainer's command line, a run's rows and files."""

from __future__ import annotations

import csv
import json
import os
import sys
import time
from pathlib import Path

from smile_marl.runs.lease import LEASE_FILE, LEASE_LOST_EXIT
from smile_marl.runs.lock import LOCK_FILE

#: metrics.csv's wall-clock columns (differ between two runs of the same settings)
WALL_CLOCK = {"time", "charts/SPS", "time/collect", "time/update"}


def train_cmd() -> list[str]:
    """``smile-train`` as installed beside this Python (else ``python -m``)."""
    exe = Path(sys.executable).with_name("smile-train")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "smile_marl.algos.train"]


def metric_rows(run_dir: Path) -> list[dict[str, str]]:
    """``metrics.csv``'s rows without the wall-clock columns."""
    with open(run_dir / "metrics.csv", newline="") as f:
        return [{k: v for k, v in r.items() if k not in WALL_CLOCK} for r in csv.DictReader(f)]


def snapshot(run_dir: Path) -> dict[str, bytes]:
    """Every file of the run dir (but the lock) by its relative path, with its bytes."""
    return {
        str(p.relative_to(run_dir)): p.read_bytes()
        for p in sorted(run_dir.rglob("*"))
        if p.is_file() and p.name != LOCK_FILE
    }


def plant_foreign_lease(
    run_dir: Path, *, age: float, timeout: float = 120.0, token: str = "f0reign"
) -> dict:
    """A lease of a writer on another host (``node-b``), last beating ``age`` seconds ago."""
    info = {
        "host": "node-b", "pid": 4242, "role": "smile-train", "since": "2026-12-16T10:00:00",
        "token": token, "timeout": timeout, "beat": time.time() - age,
    }  # fmt: skip
    tmp = run_dir / f"{LEASE_FILE}.planting"
    tmp.write_text(json.dumps(info) + "\n")
    os.replace(tmp, run_dir / LEASE_FILE)  # at once, as a writer's lease is: never half-read
    return info


def lease_lost_line(returncode: int, err: str) -> str:
    """The one line of a trainer that lost its lease (exit LEASE_LOST_EXIT, no traceback)."""
    assert returncode == LEASE_LOST_EXIT, err[-2000:]
    lines = [ln for ln in err.splitlines() if ln.startswith("smile-train:")]
    assert len(lines) == 1 and "Traceback" not in err, err[-2000:]
    return lines[0]
