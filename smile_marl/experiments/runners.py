"""Which grids run under a grid root, on which hosts, and how to ask them to stop.

A running grid (``smile-grid run``, either launcher) announces itself in each root it runs runs
under: ``<root>/.runner.<host>.<pid>`` holds its host, pid, launcher, start time and a heartbeat
renewed every :data:`BEAT` seconds. A runner is **live** if, on this host, its process exists;
on another host, if its heartbeat is younger than its timeout (the lease timeout,
:func:`~smile_marl.algos.lease.lease_timeout`: a runner whose host died stops counting then).

:func:`request_stop` (``smile-grid stop``) reaches every live runner, on any host: it writes
``<root>/.stop.<host>.<pid>`` (``after``: start no new run, exit when the running runs end;
``now``: stop the running runs too, as SIGTERM does), which the runner reads within a second;
a runner on this host asked to stop ``now`` also gets SIGTERM at once. Runner files of grids
from before hosts were named (``.runner.<pid>``) are read as this host's.
"""

from __future__ import annotations

import datetime
import json
import os
import signal
import socket
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from smile_marl.algos.lease import lease_timeout

__all__ = ["BEAT", "Announcement", "Runner", "live_runners", "request_stop"]

BEAT = 10.0  # seconds between a runner's heartbeats
_RUNNER, _STOP = ".runner.", ".stop."


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # alive, someone else's
    return True


def _safe(host: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in host) or "host"


@dataclass(frozen=True)
class Runner:
    """A grid that announced itself under a root."""

    host: str
    pid: int
    launcher: str
    since: str
    beat: float
    timeout: float
    stop_file: Path  # where a stop request for it goes

    @property
    def local(self) -> bool:
        return self.host == socket.gethostname()

    def live(self) -> bool:
        if self.local:
            return _pid_alive(self.pid)
        return time.time() - self.beat < self.timeout

    def describe(self) -> str:
        return f"pid {self.pid} on host {self.host}"


def _read(path: Path) -> Runner | None:
    suffix = path.name[len(_RUNNER) :]
    if suffix.isdigit():  # a grid from before hosts were named: this host's
        return Runner(
            socket.gethostname(),
            int(suffix),
            "local",
            "",
            0.0,
            0.0,
            path.parent / f"{_STOP}{suffix}",
        )
    try:
        data = json.loads(path.read_text())
        host, pid = str(data["host"]), int(data["pid"])
        return Runner(
            host, pid, str(data.get("launcher", "local")), str(data.get("since", "")),
            float(data["beat"]), float(data["timeout"]), path.parent / f"{_STOP}{suffix}",
        )  # fmt: skip
    except (OSError, ValueError, KeyError, TypeError):
        return None


def live_runners(root: str | Path) -> list[Runner]:
    """The live grids running runs under ``root``, on every host."""
    root = Path(root)
    found = []
    for path in sorted(root.glob(f"{_RUNNER}*")) if root.is_dir() else []:
        if path.name.endswith(".tmp"):
            continue
        runner = _read(path)
        if runner is not None and runner.live():
            found.append(runner)
    return found


def request_stop(root: str | Path, *, now: bool = False) -> list[Runner]:
    """Ask every grid running under ``root`` to stop; returns them (empty: none runs).

    By default each starts no new run and exits when its running runs end; ``now``: each stops
    its running runs at once (they resume from their last checkpoint next time)."""
    runners = live_runners(root)
    for runner in runners:
        runner.stop_file.write_text("now\n" if now else "after\n")
        if now and runner.local:
            os.kill(runner.pid, signal.SIGTERM)
    return runners


class Announcement:
    """This process's runner files under ``roots``, with their heartbeat, until :meth:`close`."""

    def __init__(self, roots: list[Path], *, todo: int, launcher: str) -> None:
        self.roots = roots
        self.name = f"{_safe(socket.gethostname())}.{os.getpid()}"
        self._info = {
            "host": socket.gethostname(), "pid": os.getpid(), "launcher": launcher,
            "since": datetime.datetime.now().isoformat(timespec="seconds"),
            "timeout": lease_timeout(), "runs": todo,
        }  # fmt: skip
        self._stop = threading.Event()
        for root in roots:
            root.mkdir(parents=True, exist_ok=True)
            (root / f"{_STOP}{self.name}").unlink(missing_ok=True)  # an old request
        self._beat()
        self._thread = threading.Thread(target=self._loop, name="smile-grid-beat", daemon=True)
        self._thread.start()

    def _beat(self) -> None:
        text = json.dumps({**self._info, "beat": time.time()}) + "\n"
        for root in self.roots:
            tmp = root / f"{_RUNNER}{self.name}.tmp"
            try:
                tmp.write_text(text)
                os.replace(tmp, root / f"{_RUNNER}{self.name}")
            except OSError:
                continue  # storage away for a moment: the next beat tries again

    def _loop(self) -> None:
        while not self._stop.wait(BEAT):
            self._beat()

    def stop_requested(self) -> str | None:
        """``"after"`` or ``"now"`` if a stop was asked for (the strongest asked), else None."""
        asked = None
        for root in self.roots:
            try:
                text = (root / f"{_STOP}{self.name}").read_text().strip()
            except OSError:
                continue
            if text == "now":
                return "now"
            asked = "after"
        return asked

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        for root in self.roots:
            (root / f"{_RUNNER}{self.name}").unlink(missing_ok=True)
            (root / f"{_RUNNER}{self.name}.tmp").unlink(missing_ok=True)
            (root / f"{_STOP}{self.name}").unlink(missing_ok=True)
