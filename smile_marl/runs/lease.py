"""A run dir's lease: who writes it, on which host, and whether that writer is still alive.

The run dir's ``flock`` (:mod:`smile_marl.runs.run_dir`) is exact on one host: the kernel drops
it when its process dies. Across hosts sharing a run dir over network storage it is not enough
(some file systems do not share ``flock`` between clients; a host that dies holds nothing the
others can see die). The lease covers that case:

* ``<run_dir>/.smile-train.lease`` holds its owner's ``host``, ``pid``, ``role``, ``since``, a
  random ``token``, the owner's ``timeout`` and ``beat``: the wall-clock time of its latest
  heartbeat. The owner renews ``beat`` every ``timeout / 8`` seconds from a daemon thread.
* A lease is **live** while its last heartbeat is younger than its ``timeout`` (the owner's:
  ``SMILE_LEASE_TIMEOUT`` seconds, default :data:`DEFAULT_TIMEOUT` = 120). A live lease of
  another host refuses every other writer, whatever ``flock`` says.
* A lease whose heartbeat stopped (its host died, or its process was paused longer than the
  timeout) is **taken over** by the next writer, which moves it to
  ``.smile-train.lease.expired-<token>`` (kept, as a record) and writes its own. A lease of this
  host is taken over at once if its process is not provably alive (the lease names its boot id
  and start time, :class:`~smile_marl.runs.processes.ProcessId`); one whose process runs refuses
  every other writer, even one that got the ``flock`` (the lock file was deleted, and a new one
  made). A file in the lease's place that is not a lease (malformed, or not a regular file) is
  nobody's: it is moved aside as ``.smile-train.lease.malformed-<random>`` and the lease taken.
* **Fencing.** The owner checks before each write that the lease still carries its token
  (:meth:`Lease.check`); a writer that finds itself taken over (it was paused past its timeout)
  raises :class:`LeaseLost` and writes nothing more.

Hosts compare heartbeats by wall clock: their clocks must agree (NTP) to well within the timeout.
"""

from __future__ import annotations

import datetime
import json
import os
import secrets
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from smile_marl.runs import safe_files as sf
from smile_marl.runs.processes import ProcessId

__all__ = [
    "DEFAULT_TIMEOUT",
    "LEASE_FILE",
    "LEASE_LOST_EXIT",
    "LEASE_TOKEN_ENV",
    "TIMEOUT_ENV",
    "Lease",
    "LeaseInfo",
    "LeaseLost",
    "lease_timeout",
    "read_lease",
    "release_token",
]

LEASE_FILE = ".smile-train.lease"
TIMEOUT_ENV = "SMILE_LEASE_TIMEOUT"  # seconds a lease lives after its last heartbeat
LEASE_TOKEN_ENV = "SMILE_RUN_LEASE_TOKEN"  # set by smile-grid: the lease its trainer takes up
DEFAULT_TIMEOUT = 120.0
LEASE_LOST_EXIT = 75  # smile-train's exit status when its lease was taken over (EX_TEMPFAIL)
_MAX_LEASE = 4096  # bytes: a lease is one short line


class LeaseLost(RuntimeError):
    """This process's lease on its run dir was taken over: it must not write the run dir."""


def lease_timeout() -> float:
    """The lease timeout this process declares: ``SMILE_LEASE_TIMEOUT`` or the default."""
    value = os.environ.get(TIMEOUT_ENV)
    if value is None:
        return DEFAULT_TIMEOUT
    try:
        timeout = float(value)
    except ValueError:
        timeout = float("nan")
    if not timeout > 0 or timeout == float("inf"):
        raise ValueError(f"{TIMEOUT_ENV}: expected a positive number of seconds, got {value!r}")
    return timeout


@dataclass(frozen=True)
class LeaseInfo:
    """A lease as its file holds it."""

    host: str
    pid: int
    role: str
    since: str
    token: str
    timeout: float
    beat: float  # time.time() of the latest heartbeat
    boot: str = ""  # the owner's kernel boot id and process start time (ProcessId)
    start: int | None = None

    @property
    def process(self) -> ProcessId:
        return ProcessId(self.host, self.boot, self.pid, self.start)

    def age(self, now: float | None = None) -> float:
        """Seconds since the latest heartbeat."""
        return (time.time() if now is None else now) - self.beat

    def live(self, now: float | None = None) -> bool:
        return self.age(now) < self.timeout

    def on_this_host(self) -> bool:
        return self.process.on_this_host()

    def describe(self) -> str:
        host, since = sf.printable(self.host, limit=64), sf.printable(self.since, limit=40)
        age = max(0.0, self.age())
        return f"pid {self.pid} on host {host} (since {since}; last heartbeat {age:.0f} s ago)"


def _path(run_dir: Path) -> Path:
    return Path(run_dir) / LEASE_FILE


_MISSING, _MALFORMED = "missing", "malformed"


def _parse(raw: bytes) -> LeaseInfo:
    data = json.loads(raw)
    p = ProcessId.from_record(data)
    token, timeout, beat = data["token"], float(data["timeout"]), float(data["beat"])
    if not isinstance(token, str) or not token or not timeout > 0 or beat != beat:
        raise ValueError("not a lease")
    return LeaseInfo(
        host=p.host, pid=p.pid, role=str(data["role"]), since=str(data["since"]), token=token,
        timeout=timeout, beat=beat, boot=p.boot, start=p.start,
    )  # fmt: skip


def _read_in(d: sf.SafeDir, name: str) -> LeaseInfo | str:
    """The lease in ``d``'s file ``name``, or why not: :data:`_MISSING` or :data:`_MALFORMED`
    (not a regular file, too large, not a lease record)."""
    try:
        raw = d.read_bytes(name, limit=_MAX_LEASE)
    except FileNotFoundError:
        return _MISSING
    except OSError:
        return _MALFORMED if d.lstat(name) is not None else _MISSING
    try:
        return _parse(raw)
    except (ValueError, KeyError, TypeError, RecursionError):
        return _MALFORMED


def read_lease(run_dir: str | Path, *, path: Path | None = None) -> LeaseInfo | None:
    """The run dir's lease, or None (no lease, or one that does not read as a lease)."""
    path = path or _path(Path(run_dir))
    try:
        with sf.open_dir(path.parent) as d:
            found = _read_in(d, path.name)
    except OSError:
        return None
    return found if isinstance(found, LeaseInfo) else None


class Lease:
    """This process's lease on a run dir (see the module). Take it with :meth:`acquire`."""

    def __init__(self, run_dir: Path, token: str, role: str, timeout: float) -> None:
        self.run_dir = Path(run_dir)
        self.token = token
        self.role = role
        self.timeout = timeout
        self.since = datetime.datetime.now().isoformat(timespec="seconds")
        self.took_over: LeaseInfo | None = None  # the expired lease this one replaced
        self._lost: str | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # -- taking it ---------------------------------------------------------------------------
    @classmethod
    def acquire(
        cls,
        run_dir: str | Path,
        *,
        role: str,
        timeout: float | None = None,
        adopt: str | None = None,
    ) -> Lease:
        """Take the run dir's lease; the caller holds the run dir's ``flock`` (so a lease of
        this host is a dead process's). ``adopt``: the token of a lease handed down (smile-grid
        to its trainer), taken up as it is. A ValueError names the live holder of another host;
        nothing is changed then."""
        run_dir = Path(run_dir)
        lease = cls(run_dir, adopt or secrets.token_hex(8), role,
                    lease_timeout() if timeout is None else timeout)  # fmt: skip
        for _ in range(10):  # each pass either ends or sees another writer's move
            with sf.open_dir(run_dir) as d:
                current = _read_in(d, LEASE_FILE)
                if current == _MALFORMED:
                    d.move_to(LEASE_FILE, d, f"{LEASE_FILE}.malformed-{secrets.token_hex(4)}")
                    continue
                if isinstance(current, LeaseInfo):
                    if current.token == lease.token:
                        lease.beat()  # taken up: now ours, with our pid and role
                        return lease
                    # this host: its process runs (the flock alone does not prove it gone: the
                    # lock file may have been deleted and made anew); another host: its heartbeat
                    here = current.on_this_host()
                    live = current.process.proven_alive() if here else current.live()
                    if live:
                        until = (
                            "is held while that process runs" if here else
                            f"is taken over {current.timeout:.0f} s after its last heartbeat"
                        )  # fmt: skip
                        raise ValueError(
                            f"config run_dir: {run_dir} is leased by {current.describe()}; "
                            f"its lease {until} (one process writes a run dir at a time)"
                        )
                    if not lease._retire(d, current):
                        continue
                    lease.took_over = current
                if lease._create(d):
                    return lease
        raise ValueError(f"config run_dir: {run_dir}: its lease keeps changing; try again")

    def _retire(self, d: sf.SafeDir, expired: LeaseInfo) -> bool:
        """Move the expired lease aside; False if it changed meanwhile (someone else's move)."""
        aside = f"{LEASE_FILE}.expired-{sf.printable(expired.token, limit=32).replace('/', '_')}"
        try:
            d.move_to(LEASE_FILE, d, aside)
        except FileNotFoundError:
            return False
        moved = _read_in(d, aside)
        if not isinstance(moved, LeaseInfo) or moved.token != expired.token:  # a fresh one: back
            try:
                os.link(aside, LEASE_FILE, src_dir_fd=d.fd, dst_dir_fd=d.fd, follow_symlinks=False)
            except FileExistsError:
                pass
            d.unlink(aside)
            return False
        return True

    def _record(self) -> bytes:
        info = {
            **ProcessId.mine().record(), "role": self.role, "since": self.since,
            "token": self.token, "timeout": self.timeout, "beat": time.time(),
        }  # fmt: skip
        return (json.dumps(info) + "\n").encode()

    def _tmp_name(self) -> str:
        return f"{LEASE_FILE}.{self.token}.tmp"

    def _create(self, d: sf.SafeDir) -> bool:
        tmp = self._tmp_name()
        fd = d.create_new(tmp)
        try:
            os.write(fd, self._record())
            os.fsync(fd)
        finally:
            os.close(fd)
        try:  # atomic: fails if a lease appeared meanwhile
            os.link(tmp, LEASE_FILE, src_dir_fd=d.fd, dst_dir_fd=d.fd, follow_symlinks=False)
            return True
        except FileExistsError:
            return False
        finally:
            d.unlink(tmp)

    # -- holding it --------------------------------------------------------------------------
    def _still_ours(self) -> bool:
        """Whether the lease file still carries our token (if not, :attr:`_lost` says who)."""
        current = read_lease(self.run_dir)
        if current is not None and current.token == self.token:
            return True
        if self._lost is None:
            who = current.describe() if current is not None else "nobody (its file is gone)"
            self._lost = f"taken over by {who}"
        return False

    def beat(self) -> None:
        """Renew the heartbeat, if the lease is still ours (else :meth:`check` raises)."""
        if self._still_ours():
            with sf.open_dir(self.run_dir) as d:
                d.write_atomic(LEASE_FILE, self._record(), tmp=self._tmp_name())

    def start_heartbeat(self, interval: float | None = None) -> None:
        """Renew the lease every ``interval`` seconds (default ``timeout / 8``) in a daemon
        thread, until :meth:`release`."""
        if self._thread is not None:
            return
        every = self.timeout / 8 if interval is None else interval

        def loop() -> None:
            while not self._stop.wait(every):
                try:
                    self.beat()
                except OSError:  # storage away for a moment: the next beat tries again
                    continue
                if self._lost is not None:
                    return

        self._thread = threading.Thread(target=loop, name="smile-lease-heartbeat", daemon=True)
        self._thread.start()

    def check(self) -> None:
        """Raise :class:`LeaseLost` if the lease is no longer this process's."""
        if self._lost is None:
            self._still_ours()
        if self._lost is not None:
            raise LeaseLost(
                f"run dir {self.run_dir}: this process's lease was {self._lost} (no heartbeat "
                f"for over {self.timeout:.0f} s: paused, or its storage was away); it writes "
                "nothing more"
            )

    def release(self) -> None:
        """Stop the heartbeat and remove the lease file if it is still ours."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=5)
        release_token(self.run_dir, self.token)

    def handoff(self) -> None:
        """Stop the heartbeat, leaving the lease file for the child process that takes it up
        (its :data:`LEASE_TOKEN_ENV`: ``adopt``)."""
        self._stop.set()


def release_token(run_dir: str | Path, token: str) -> None:
    """Remove the run dir's lease file if it carries ``token`` (a lease handed to a child that
    has exited, or this process's own)."""
    current = read_lease(run_dir)
    if current is not None and current.token == token:
        try:
            with sf.open_dir(Path(run_dir)) as d:
                d.unlink(LEASE_FILE)
        except OSError:
            pass
