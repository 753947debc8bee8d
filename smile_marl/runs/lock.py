"""One writer per run dir: the lock and, across hosts, its lease.

:func:`lock` takes an exclusive ``fcntl.flock`` on ``<run_dir>/.smile-train.lock`` for the
writer's whole life; the kernel drops it when the process dies, so a SIGKILL leaves no stale
lock. A second writer gets a ValueError naming the holder's pid and host. ``smile-grid`` takes the
same lock before it starts a run (:func:`try_lock`) and hands it to the trainer (the open file is
inherited; :data:`LOCK_FD_ENV` says which descriptor), so that two grids never start one run
twice and no status probe races a starting run.

Across hosts, under the flock, the writer holds the run dir's lease (:mod:`smile_marl.runs.lease`:
host, boot, pid and a heartbeat in ``.smile-train.lease``): a live lease of another host refuses
every other writer; an expired one (its host died) is taken over; a writer whose lease was taken
over writes nothing more (:meth:`RunLock.check`). The lock file is opened through
:mod:`smile_marl.runs.safe_files` (never through a symlink, never a FIFO).
"""

from __future__ import annotations

import datetime
import fcntl
import json
import os
import socket
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from smile_marl.runs import safe_files as sf
from smile_marl.runs.lease import LEASE_TOKEN_ENV, Lease, read_lease

__all__ = ["LOCK_FD_ENV", "LOCK_FILE", "RunLock", "holder", "lock", "try_lock"]

LOCK_FILE = ".smile-train.lock"
LOCK_FD_ENV = "SMILE_RUN_LOCK_FD"  # set by smile-grid: the inherited descriptor holding the lock


@dataclass
class RunLock:
    """An exclusive lock on a run dir, held while ``fd`` stays open, and its
    :class:`~smile_marl.runs.lease.Lease` (the guard across hosts)."""

    path: Path
    fd: int
    lease: Lease | None = None

    def check(self) -> None:
        """Before a write: raise :class:`~smile_marl.runs.lease.LeaseLost` if another host
        took the run dir over (this process was paused past its lease's timeout)."""
        if self.lease is not None:
            self.lease.check()

    def record(self, role: str) -> None:
        """Write who holds the lock (pid, host, since, role) into the lock file."""
        info = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "since": datetime.datetime.now().isoformat(timespec="seconds"),
            "role": role,
        }
        data = (json.dumps(info) + "\n").encode()
        os.ftruncate(self.fd, 0)
        os.pwrite(self.fd, data, 0)

    def release(self, *, handed_down: bool = False) -> None:
        """Drop the lock and the lease; ``handed_down``: a child process took both up (its
        inherited descriptor holds the flock, :data:`~smile_marl.runs.lease.LEASE_TOKEN_ENV`
        named the lease), so the lease file stays."""
        if self.lease is not None:
            if handed_down:
                self.lease.handoff()
            else:
                self.lease.release()
            self.lease = None
        if self.fd >= 0:
            os.close(self.fd)  # closing the last descriptor drops the flock
            self.fd = -1

    def handoff_env(self) -> dict[str, str]:
        """The environment a child needs to take this lock and lease up (smile-grid)."""
        env = {LOCK_FD_ENV: str(self.fd)}
        if self.lease is not None:
            env[LEASE_TOKEN_ENV] = self.lease.token
        return env


def _open_lock(run_dir: Path, *, create: bool) -> int | None:
    """The lock file's descriptor (made if missing and ``create``), never through a symlink;
    None if it is missing. A ValueError if it cannot be opened (a symlink, a FIFO, …)."""
    path = run_dir / LOCK_FILE
    try:
        with sf.open_dir(run_dir) as d:
            return d.open_fd(LOCK_FILE, os.O_RDWR | os.O_CREAT if create else os.O_RDONLY)
    except FileNotFoundError:
        return None
    except OSError as err:
        why = err.what if isinstance(err, sf.UnsafeFile) else err.strerror
        raise ValueError(
            f"config run_dir: cannot open {sf.printable(str(path))!r} ({why})"
        ) from None


def _still_the_lock_file(run_dir: Path, fd: int) -> bool:
    """The descriptor ``fd`` is the file that holds the lock file's name now (not one deleted
    or replaced since it was opened)."""
    try:
        st, now = os.fstat(fd), os.lstat(run_dir / LOCK_FILE)
    except OSError:
        return False
    return (st.st_dev, st.st_ino) == (now.st_dev, now.st_ino)


def _flock(fd: int) -> bool:
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def _describe(fd: int) -> str:
    try:
        info = json.loads(os.pread(fd, 4096, 0).decode())
        who = f"pid {int(info['pid'])} on host {info['host']} (since {info['since']})"
        return sf.printable(who, limit=160)
    except (OSError, ValueError, KeyError, TypeError, RecursionError):
        return "another process"


def _inherited(run_dir: Path) -> RunLock | None:
    """The lock smile-grid took for this run dir and passed down (see :data:`LOCK_FD_ENV`)."""
    value = os.environ.pop(LOCK_FD_ENV, None)
    token = os.environ.pop(LEASE_TOKEN_ENV, None)
    if value is None:
        return None
    path = run_dir / LOCK_FILE
    try:
        fd = int(value)
        st, mine = os.fstat(fd), os.lstat(path)
    except (ValueError, OSError):
        return None
    if (st.st_dev, st.st_ino) != (mine.st_dev, mine.st_ino) or not _flock(fd):
        return None  # not this run dir's lock: take it the ordinary way
    os.set_inheritable(fd, False)
    held = RunLock(path, fd)
    _take_lease(held, run_dir, role="smile-train", adopt=token)
    return held


def _take_lease(held: RunLock, run_dir: Path, *, role: str, adopt: str | None = None) -> None:
    """Take the lease under the flock ``held`` (released again if the lease is refused)."""
    try:
        held.lease = Lease.acquire(run_dir, role=role, adopt=adopt)
    except BaseException:
        held.release()
        raise


def lock(run_dir: str | Path, *, wait: float = 2.0) -> RunLock:
    """Take the run dir's lock (made if missing) for the calling process, waiting up to ``wait``
    seconds for a brief holder (a status probe); a ValueError names a lasting holder."""
    run_dir = Path(run_dir)
    inherited = _inherited(run_dir)
    if inherited is not None:
        inherited.record("smile-train")
        assert inherited.lease is not None
        inherited.lease.start_heartbeat()
        return inherited
    deadline = time.monotonic() + wait
    while True:
        fd = _open_lock(run_dir, create=True)
        assert fd is not None
        if _flock(fd):
            if _still_the_lock_file(run_dir, fd):
                break
            os.close(fd)  # locked a file deleted meanwhile: take the one there now
            continue
        if time.monotonic() >= deadline:
            who = _describe(fd)
            os.close(fd)
            raise ValueError(
                f"config run_dir: {run_dir} is in use by {who}; one process writes a run dir "
                "at a time (wait for it, or choose another run_dir)"
            )
        os.close(fd)
        time.sleep(0.05)
    held = RunLock(run_dir / LOCK_FILE, fd)
    _take_lease(held, run_dir, role="smile-train")
    held.record("smile-train")
    assert held.lease is not None
    gone = held.lease.took_over
    if gone is not None and not gone.on_this_host():
        sys.stderr.write(
            f"smile-train: run dir {run_dir}: took over the expired lease of {gone.describe()} "
            f"(its timeout: {gone.timeout:.0f} s)\n"
        )
    held.lease.start_heartbeat()
    return held


def try_lock(run_dir: str | Path, *, role: str) -> RunLock | None:
    """The run dir's lock if nobody holds it (made if missing), else None; never waits."""
    run_dir = Path(run_dir)
    fd = _open_lock(run_dir, create=True)
    assert fd is not None
    if not _flock(fd) or not _still_the_lock_file(run_dir, fd):
        os.close(fd)
        return None
    held = RunLock(run_dir / LOCK_FILE, fd)
    try:
        _take_lease(held, run_dir, role=role)
    except ValueError:
        return None  # leased by a live process of another host
    held.record(role)
    return held


def holder(run_dir: str | Path) -> str | None:
    """Who holds the run dir's lock now (``"pid N on host H (since T)"``), or None."""
    run_dir = Path(run_dir)
    lease = read_lease(run_dir)
    try:
        fd = _open_lock(run_dir, create=False)
    except ValueError:
        fd = None  # not a lock file (a planted symlink or FIFO): only the lease can tell
    if fd is None:  # never locked here: a writer on another host may hold its lease
        live_elsewhere = lease is not None and lease.live() and not lease.on_this_host()
        return lease.describe() if live_elsewhere else None
    try:
        if _flock(fd):  # our probe held it for an instant and drops it on close
            if lease is not None and lease.live() and not lease.on_this_host():
                return lease.describe()  # a writer on another host (flock not shared)
            return None
        if lease is not None and (lease.live() or lease.on_this_host()):
            return lease.describe()
        return _describe(fd)
    finally:
        os.close(fd)
