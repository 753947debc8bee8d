"""Which grids run under a grid root, on which hosts, and how to ask them to stop.

A running grid (``smile-grid run``, either launcher) announces itself in each root it runs runs
under: ``<root>/.runner.<host>.<pid>`` holds its host, the kernel's boot id, its pid and the
process's start time (:class:`~smile_marl.runs.processes.ProcessId`), a random token, its launcher,
start date and a heartbeat renewed every :data:`BEAT` seconds. A runner is **live** if, on this
host, its process provably runs (same boot, pid and start time: a reused pid is not it); on
another host, if its heartbeat is younger than its timeout (the lease timeout,
:func:`~smile_marl.runs.lease.lease_timeout`: a runner whose host died stops counting then).
A runner file of this host whose process is provably gone is stale and removed.

:func:`request_stop` (``smile-grid stop``) reaches every live runner, on any host: it writes
``<root>/.stop.<host>.<pid>`` (``after``: start no new run, exit when the running runs end;
``now``: stop the running runs too, as SIGTERM does), which the runner reads within a second;
a runner on this host asked to stop ``now`` also gets SIGTERM at once, but only if its process
is proven to be the grid that wrote the file (pid > 1, start time and command line matching):
a runner file names a process, it never makes one a target. Every file here is read and written
through :mod:`smile_marl.runs.safe_files` (no symlink followed, regular files only, bounded reads).
"""

from __future__ import annotations

import datetime
import json
import os
import secrets
import signal
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from smile_marl.runs import safe_files as sf
from smile_marl.runs.lease import lease_timeout
from smile_marl.runs.processes import ProcessId

__all__ = ["BEAT", "Announcement", "Runner", "live_runners", "request_stop"]

BEAT = 10.0  # seconds between a runner's heartbeats
_RUNNER, _STOP = ".runner.", ".stop."
_MAX_RECORD = 4096  # bytes: a runner or stop file is one short line
_COMMAND = "smile"  # in a grid's command line (smile-grid, python -m smile_marl.experiments)


def _safe(host: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in host) or "host"


@dataclass(frozen=True)
class Runner:
    """A grid that announced itself under a root."""

    process: ProcessId
    token: str
    launcher: str
    since: str
    beat: float
    timeout: float
    path: Path  # its runner file
    stop_file: Path  # where a stop request for it goes

    @property
    def host(self) -> str:
        return self.process.host

    @property
    def pid(self) -> int:
        return self.process.pid

    @property
    def local(self) -> bool:
        return self.process.on_this_host()

    def live(self) -> bool:
        if self.local:
            return self.process.proven_alive()
        return time.time() - self.beat < self.timeout

    def stale(self) -> bool:
        """This host's runner whose process provably ended (or a reused pid)."""
        return self.local and self.process.proven_gone()

    def describe(self) -> str:
        return f"pid {self.pid} on host {sf.printable(self.host, limit=64)}"


def _read(root: sf.SafeDir, name: str) -> Runner | None:
    """The runner file ``name`` of ``root``, or None: not a regular file, not a runner record
    (a file of an older version, a planted one), or a record of the wrong shape."""
    try:
        data = json.loads(root.read_bytes(name, limit=_MAX_RECORD))
        process = ProcessId.from_record(data)
        token, beat, timeout = data["token"], float(data["beat"]), float(data["timeout"])
        if not isinstance(token, str) or not (timeout > 0 and beat == beat):
            raise ValueError(name)
        suffix = name[len(_RUNNER) :]
        if suffix != f"{_safe(process.host)}.{process.pid}":  # the name is its host and pid
            raise ValueError(name)
        return Runner(
            process, token, str(data.get("launcher", "local")), str(data.get("since", "")),
            beat, timeout, root.path / name, root.path / f"{_STOP}{suffix}",
        )  # fmt: skip
    except (OSError, ValueError, KeyError, TypeError, RecursionError):
        return None


def _runner_names(root: sf.SafeDir) -> list[str]:
    return [
        n for n in root.names()
        if n.startswith(_RUNNER) and not n.endswith(".tmp") and root.is_regular(n)
    ]  # fmt: skip


def live_runners(root: str | Path) -> list[Runner]:
    """The live grids running runs under ``root``, on every host. Stale runner files of this
    host (their process provably gone) are removed on the way."""
    root = Path(root)
    if not root.is_dir():
        return []
    found = []
    with sf.open_dir(root, follow=True) as d:
        for name in _runner_names(d):
            runner = _read(d, name)
            if runner is None:
                continue
            if runner.stale():
                d.unlink(name)
                continue
            if runner.live():
                found.append(runner)
    return found


def request_stop(root: str | Path, *, now: bool = False) -> list[Runner]:
    """Ask every grid running under ``root`` to stop; returns them (empty: none runs).

    By default each starts no new run and exits when its running runs end; ``now``: each stops
    its running runs at once (they resume from their last checkpoint next time). A grid of this
    host is also sent SIGTERM, if its process is proven to be the grid that announced itself."""
    runners = live_runners(root)
    if not runners:
        return []
    with sf.open_dir(Path(root), follow=True) as d:
        for runner in runners:
            d.write_atomic(runner.stop_file.name, "now\n" if now else "after\n")
            if now and runner.local and runner.process.proven_alive(command=_COMMAND):
                os.kill(runner.pid, signal.SIGTERM)
    return runners


class Announcement:
    """This process's runner files under ``roots``, with their heartbeat, until :meth:`close`."""

    def __init__(self, roots: list[Path], *, todo: int, launcher: str) -> None:
        self.roots = [Path(r).resolve() for r in roots]
        me = ProcessId.mine()
        self.name = f"{_safe(me.host)}.{me.pid}"
        self._info: dict[str, Any] = {
            **me.record(), "token": secrets.token_hex(8), "launcher": launcher,
            "since": datetime.datetime.now().isoformat(timespec="seconds"),
            "timeout": lease_timeout(), "runs": todo,
        }  # fmt: skip
        self._stop = threading.Event()
        for root in self.roots:
            root.mkdir(parents=True, exist_ok=True)
            with sf.open_dir(root, follow=True) as d:
                d.unlink(f"{_STOP}{self.name}")  # an old request
        self._beat()
        self._thread = threading.Thread(target=self._loop, name="smile-grid-beat", daemon=True)
        self._thread.start()

    def _beat(self) -> None:
        text = json.dumps({**self._info, "beat": time.time()}) + "\n"
        for root in self.roots:
            try:
                with sf.open_dir(root, follow=True) as d:
                    d.write_atomic(f"{_RUNNER}{self.name}", text)
            except OSError:
                continue  # storage away for a moment (or a planted file): the next beat tries again

    def _loop(self) -> None:
        while not self._stop.wait(BEAT):
            self._beat()

    def stop_requested(self) -> str | None:
        """``"after"`` or ``"now"`` if a stop was asked for (the strongest asked), else None.
        A stop file that is not a regular file is not a request."""
        asked = None
        for root in self.roots:
            try:
                with sf.open_dir(root, follow=True) as d:
                    text = d.read_text(f"{_STOP}{self.name}", limit=_MAX_RECORD).strip()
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
            try:
                with sf.open_dir(root, follow=True) as d:
                    for name in (f"{_RUNNER}{self.name}", f"{_RUNNER}{self.name}.tmp",
                                 f"{_STOP}{self.name}"):  # fmt: skip
                        d.unlink(name)
            except OSError:
                continue
