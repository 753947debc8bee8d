"""Which process a record in a shared folder names, and whether that process is provably alive.

A pid alone proves nothing: anyone who can write a runner or lease file can name any pid, and a
pid is reused once its process ends. A :class:`ProcessId` therefore holds the host, the kernel's
boot id, the pid and the process's **start time** (``/proc/<pid>/stat``, clock ticks since boot):
a live process on this host is the one named only if all of them match now. Where ``/proc`` is
missing (not Linux) nothing can be proven, and :meth:`ProcessId.proven_alive` says so (False):
callers then never signal, and fall back to heartbeats for liveness.

Standard library only.
"""

from __future__ import annotations

import os
import socket
from dataclasses import dataclass
from typing import Any

__all__ = ["ProcessId", "boot_id", "command_line", "python_command", "start_time"]


def boot_id() -> str:
    """This kernel boot's id (Linux), or ``""``."""
    try:
        with open("/proc/sys/kernel/random/boot_id") as f:
            return f.read(64).strip()
    except OSError:
        return ""


def start_time(pid: int) -> int | None:
    """The start time of process ``pid`` in clock ticks since boot (Linux), or None: no such
    process, or no way to tell."""
    if not isinstance(pid, int) or pid <= 0:
        return None
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            raw = f.read(4096)
    except OSError:
        return None
    # "pid (comm) state ppid …": comm may hold spaces and parentheses; fields after the last ')'.
    fields = raw[raw.rfind(b")") + 2 :].split()
    try:
        return int(fields[19])  # field 22 of the whole line
    except (IndexError, ValueError):
        return None


def command_line(pid: int) -> list[str]:
    """Process ``pid``'s argv (Linux), or ``[]``."""
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            raw = f.read(1 << 16)
    except OSError:
        return []
    return [a.decode(errors="replace") for a in raw.split(b"\0") if a]


@dataclass(frozen=True)
class ProcessId:
    """A process, named well enough to be told apart from a later one with the same pid."""

    host: str
    boot: str
    pid: int
    start: int | None

    @classmethod
    def mine(cls) -> ProcessId:
        return cls.of(os.getpid())

    @classmethod
    def of(cls, pid: int) -> ProcessId:
        return cls(socket.gethostname(), boot_id(), pid, start_time(pid))

    @classmethod
    def from_record(cls, data: dict[str, Any]) -> ProcessId:
        """From a record's ``host``, ``boot``, ``pid`` and ``start`` (a ValueError if one is of the
        wrong type; ``boot`` and ``start`` may be missing: then nothing is proven)."""
        host, boot, pid, start = data["host"], data.get("boot", ""), data["pid"], data.get("start")
        if not isinstance(host, str) or not isinstance(boot, str):
            raise ValueError("host and boot must be strings")
        if not isinstance(pid, int) or isinstance(pid, bool):
            raise ValueError(f"pid must be an int, got {pid!r}")
        if start is not None and (not isinstance(start, int) or isinstance(start, bool)):
            raise ValueError(f"start must be an int, got {start!r}")
        return cls(host, boot, pid, start)

    def record(self) -> dict[str, Any]:
        return {"host": self.host, "boot": self.boot, "pid": self.pid, "start": self.start}

    def on_this_host(self) -> bool:
        """The record names this host (by name, and by boot id where both have one)."""
        if self.host != socket.gethostname():
            return False
        here = boot_id()
        return not (self.boot and here and self.boot != here)

    def proven_alive(self, *, command: str | None = None) -> bool:
        """This host's process ``pid`` runs now and is the one recorded: pid > 1, the same boot,
        the same start time (and, given ``command``, a command line that contains it)."""
        if self.pid <= 1 or self.start is None or not self.on_this_host():
            return False
        if not self.boot or self.boot != boot_id():
            return False
        if start_time(self.pid) != self.start:
            return False
        return command is None or any(command in arg for arg in command_line(self.pid))

    def proven_gone(self) -> bool:
        """This host's process ``pid`` provably is not the one recorded (it ended, or the pid
        was reused, or the machine rebooted). False where that cannot be told."""
        if not self.on_this_host() or self.start is None or not self.boot or not boot_id():
            return False
        if self.boot != boot_id():
            return True
        return start_time(self.pid) != self.start


def python_command(module: str, *args: str) -> list[str]:
    """The command that runs ``python -m module args…`` with this interpreter and **without the
    working directory on** ``sys.path`` (``-P``; on Python 3.10, which has no ``-P``, a one-line
    bootstrap that drops it first), so that a ``smile_marl/`` folder where the user stands is
    never imported in place of the installed package."""
    import sys

    if sys.version_info >= (3, 11):
        return [sys.executable, "-P", "-m", module, *args]
    boot = (
        "import runpy, sys; del sys.path[0]; "
        f"sys.argv[0] = {module!r}; runpy.run_module({module!r}, run_name='__main__', "
        "alter_sys=True)"
    )
    return [sys.executable, "-c", boot, *args]
