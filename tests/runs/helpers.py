"""What several run-dir tests share: the trainer's command line, a run's rows and files."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import subprocess
import sys
import time
import traceback
from pathlib import Path
from unittest import mock

from smile_marl.runs.lease import LEASE_FILE, LEASE_LOST_EXIT
from smile_marl.runs.lock import LOCK_FILE

#: metrics.csv's wall-clock columns (differ between two runs of the same settings)
WALL_CLOCK = {"time", "charts/SPS", "time/collect", "time/update"}


def train_cmd() -> list[str]:
    """``smile-train`` as installed beside this Python (else ``python -m``)."""
    exe = Path(sys.executable).with_name("smile-train")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "smile_marl.algos.train"]


def smile_train_here(*args: str, cwd: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    """``smile-train *args`` run in this process (its console-script entry point, Hydra and all,
    with ``sys.argv``, the working directory and ``env`` set for the call), as
    :func:`subprocess.run` would report it: exit status, stdout, stderr. A test whose trainer
    need not be a process of its own (to be killed, paused or raced) saves the seconds a fresh
    interpreter spends importing torch."""
    from hydra.core.global_hydra import GlobalHydra

    from smile_marl.algos import train

    out, err = io.StringIO(), io.StringIO()
    code: int = 0
    argv, here = sys.argv, os.getcwd()
    with mock.patch.dict(os.environ, env or {}), contextlib.redirect_stdout(out), \
            contextlib.redirect_stderr(err):  # fmt: skip
        sys.argv = ["smile-train", *args]
        os.chdir(cwd)
        GlobalHydra.instance().clear()
        try:
            train.main()
        except SystemExit as exit_:
            if isinstance(exit_.code, str):  # SystemExit("message"): printed, status 1
                print(exit_.code, file=sys.stderr)
                code = 1
            else:
                code = exit_.code or 0
        except Exception:  # noqa: BLE001 (as the interpreter does with an uncaught one: exit 1)
            traceback.print_exc()
            code = 1
        finally:
            sys.argv = argv
            os.chdir(here)
            GlobalHydra.instance().clear()
    return subprocess.CompletedProcess(["smile-train", *args], code, out.getvalue(),
                                       err.getvalue())  # fmt: skip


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
