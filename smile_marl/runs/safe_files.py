"""Files in a folder that someone else may write: a run dir or a grid root on a shared disk.

Whoever can write a run dir can plant a symlink, a FIFO or a huge file where a run file goes. This
module is the one way smile_marl opens such files, so that none of that reaches outside the
folder or hangs a command:

* **No symlink is followed** where a file of the folder is opened, created, replaced or moved:
  the folder is opened by descriptor (``O_DIRECTORY | O_NOFOLLOW``: a folder that is itself a
  symlink is refused too) and each file relative to it with ``O_NOFOLLOW``; sub-folders
  (``replaced/``) are walked the same way, one component at a time.
* **Regular files only**: a FIFO, a device or a socket is refused after a non-blocking open
  (opening a FIFO never waits), before anything is read or written; a file opened for writing
  in place (appended to) must have one link (a hard link to a file elsewhere is refused).
* **Reads are bounded**: :func:`read_bytes` and :func:`read_text` stop at a stated size.
* **Writes are atomic**: :func:`write_atomic` writes a temporary file made fresh (``O_EXCL``;
  a symlink planted under its name is removed as a name, never followed), flushes it to disk and
  renames it over the target (a rename replaces a symlink there, it never writes through it).

Every refusal is an :class:`UnsafeFile` (an ``OSError``, so that code treating an unreadable
file as "absent or unreadable" keeps doing so) whose message names the file and what it is.
:func:`printable` escapes what an untrusted string (a host name, a key, a path) may carry into a
message or a log line: newlines, terminal escapes and other control characters.

Only the standard library is used (and :mod:`smile_marl.errors`, where :class:`UnsafeFile` and
:func:`printable` live, so that the command-line tools' error handling needs nothing above it).
"""

from __future__ import annotations

import errno
import os
import stat
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

from smile_marl.errors import UnsafeFile, printable

__all__ = [
    "MAX_TEXT",
    "SafeDir",
    "UnsafeFile",
    "append_text",
    "lexists",
    "open_dir",
    "printable",
    "read_bytes",
    "read_text",
    "write_atomic",
]

MAX_TEXT = 64 * 1024 * 1024  # the largest text file read from a run dir (metrics.csv of long runs)
_DIR = os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC
_NOFOLLOW = os.O_NOFOLLOW
_READ = os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC
_KIND = {
    stat.S_IFIFO: "a FIFO",
    stat.S_IFCHR: "a character device",
    stat.S_IFBLK: "a block device",
    stat.S_IFSOCK: "a socket",
    stat.S_IFDIR: "a folder",
    stat.S_IFLNK: "a symbolic link",
}


def _kind(mode: int) -> str:
    return _KIND.get(stat.S_IFMT(mode), "not a regular file")


def _refused(path: str | Path, err: OSError) -> OSError:
    if err.errno == errno.ELOOP:
        return UnsafeFile(path, "a symbolic link (not followed)")
    if err.errno == errno.ENXIO:
        return UnsafeFile(path, "a FIFO or a device with nobody at the other end (not opened)")
    if err.errno == errno.ENOTDIR:
        return UnsafeFile(path, "not a folder (or a symbolic link to one: not followed)")
    return err


class SafeDir:
    """A folder opened once by descriptor; its files are opened relative to it, never through a
    symlink. Use it as a context manager, or :meth:`close` it."""

    def __init__(self, fd: int, path: Path) -> None:
        self.fd, self.path = fd, path

    def __enter__(self) -> SafeDir:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1

    def _name(self, name: str) -> str:
        if not name or "/" in name or name in (".", ".."):
            raise ValueError(f"{self.path}: {name!r} is not a file name")
        return name

    # -- looking ---------------------------------------------------------------------------------
    def lstat(self, name: str) -> os.stat_result | None:
        """The entry's own status (a symlink's, not its target's), or None if there is none."""
        try:
            return os.stat(self._name(name), dir_fd=self.fd, follow_symlinks=False)
        except FileNotFoundError:
            return None

    def is_regular(self, name: str) -> bool:
        st = self.lstat(name)
        return st is not None and stat.S_ISREG(st.st_mode)

    # -- reading ---------------------------------------------------------------------------------
    def open_fd(self, name: str, flags: int = _READ, mode: int = 0o644) -> int:
        """``os.open`` of a regular file of this folder (``O_NOFOLLOW | O_NONBLOCK`` added);
        anything else is closed again and refused."""
        name = self._name(name)
        try:
            fd = os.open(
                name, flags | _NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC, mode, dir_fd=self.fd
            )
        except OSError as err:
            raise _refused(self.path / name, err) from None
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            os.close(fd)
            raise UnsafeFile(self.path / name, f"{_kind(st.st_mode)}, not a regular file")
        if flags & (os.O_WRONLY | os.O_RDWR) and st.st_nlink > 1:
            os.close(fd)  # a hard link to a file elsewhere: writing it would write that file
            raise UnsafeFile(
                self.path / name, f"a file with {st.st_nlink} hard links (not written)"
            )
        os.set_blocking(fd, True)
        return fd

    def read_bytes(self, name: str, *, limit: int = MAX_TEXT) -> bytes:
        fd = self.open_fd(name)
        try:
            chunks, size = [], 0
            while True:
                chunk = os.read(fd, min(1 << 20, limit + 1 - size))
                if not chunk:
                    break
                chunks.append(chunk)
                size += len(chunk)
                if size > limit:
                    raise UnsafeFile(self.path / name, f"larger than {limit:,} bytes (not read)")
            return b"".join(chunks)
        finally:
            os.close(fd)

    def read_text(self, name: str, *, limit: int = MAX_TEXT) -> str:
        try:
            return self.read_bytes(name, limit=limit).decode()
        except UnicodeDecodeError:
            raise UnsafeFile(self.path / name, "not UTF-8 text") from None

    # -- writing ---------------------------------------------------------------------------------
    @contextmanager
    def open_append(self, name: str, *, newline: str | None = None) -> Iterator[IO[str]]:
        """A text file of this folder opened for appending (made if missing)."""
        fd = self.open_fd(name, os.O_WRONLY | os.O_APPEND | os.O_CREAT)
        with os.fdopen(fd, "a", newline=newline) as f:
            yield f

    def create_new(self, name: str) -> int:
        """Create ``name`` anew for writing: whatever holds the name (a stale temporary file, a
        planted symlink or FIFO) is unlinked as a name first, never opened."""
        flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW | os.O_CLOEXEC
        for _ in range(3):
            try:
                return os.open(self._name(name), flags, 0o644, dir_fd=self.fd)
            except FileExistsError:
                st = self.lstat(name)
                if st is not None and stat.S_ISDIR(st.st_mode):
                    raise UnsafeFile(self.path / name, "a folder where a file goes") from None
                try:
                    os.unlink(name, dir_fd=self.fd)
                except FileNotFoundError:
                    pass
        raise UnsafeFile(self.path / name, "keeps being replaced while it is written")

    def write_atomic(
        self,
        name: str,
        data: bytes | str | Callable[[IO[bytes]], Any],
        *,
        tmp: str | None = None,
        guard: Callable[[], None] | None = None,
    ) -> None:
        """Write ``name`` atomically: ``tmp`` (default ``<name>.tmp``) made fresh, filled with
        ``data`` (bytes, text, or a function writing to the binary file), flushed to disk and
        renamed over ``name``. ``guard()`` runs right before the rename, the write's one moment
        of effect (a fencing check: if it raises, the temporary file is removed and ``name`` is
        left as it was)."""
        tmp = self._name(tmp or f"{name}.tmp")
        fd = self.create_new(tmp)
        try:
            with os.fdopen(fd, "wb") as f:
                if callable(data):
                    data(f)
                else:
                    f.write(data.encode() if isinstance(data, str) else data)
                f.flush()
                os.fsync(f.fileno())
            if guard is not None:
                guard()
        except BaseException:
            self.unlink(tmp)
            raise
        st = self.lstat(name)
        if st is not None and stat.S_ISDIR(st.st_mode):
            os.unlink(tmp, dir_fd=self.fd)
            raise UnsafeFile(self.path / name, "a folder where a file goes")
        os.replace(tmp, self._name(name), src_dir_fd=self.fd, dst_dir_fd=self.fd)
        self.sync()

    def sync(self) -> None:
        try:
            os.fsync(self.fd)
        except OSError:  # pragma: no cover - a file system without directory fsync
            pass

    # -- folders and names -----------------------------------------------------------------------
    def subdir(self, name: str, *, create: bool = False) -> SafeDir:
        """The sub-folder ``name`` (made if ``create``), opened without following a symlink."""
        name = self._name(name)
        if create:
            try:
                os.mkdir(name, 0o777, dir_fd=self.fd)
            except FileExistsError:
                pass
        try:
            fd = os.open(name, _DIR | _NOFOLLOW, dir_fd=self.fd)
        except OSError as err:
            raise _refused(self.path / name, err) from None
        return SafeDir(fd, self.path / name)

    def move_to(self, name: str, dest: SafeDir, new_name: str | None = None) -> None:
        """Rename ``name`` into the folder ``dest`` (by descriptors: never through a symlink)."""
        os.rename(
            self._name(name),
            dest._name(new_name or name),
            src_dir_fd=self.fd,
            dst_dir_fd=dest.fd,
        )

    def unlink(self, name: str) -> None:
        """Remove the name (a symlink is removed itself, its target untouched)."""
        try:
            os.unlink(self._name(name), dir_fd=self.fd)
        except FileNotFoundError:
            pass

    def names(self) -> list[str]:
        return sorted(os.listdir(self.fd))


def open_dir(path: str | Path, *, follow: bool = False) -> SafeDir:
    """The folder ``path`` as a :class:`SafeDir`. ``follow``: ``path`` itself may be a symlink
    (a folder the user named); by default a symlink is refused."""
    path = Path(path)
    try:
        fd = os.open(path, _DIR | (0 if follow else _NOFOLLOW))
    except OSError as err:
        raise _refused(path, err) from None
    return SafeDir(fd, path)


def read_bytes(path: str | Path, *, limit: int = MAX_TEXT) -> bytes:
    """The regular file ``path`` (not a symlink), at most ``limit`` bytes. Reading, its folder
    may be a symlink (a run dir the user named by a link); writing, it may not."""
    path = Path(path)
    with open_dir(path.parent, follow=True) as d:
        return d.read_bytes(path.name, limit=limit)


def read_text(path: str | Path, *, limit: int = MAX_TEXT) -> str:
    """:func:`read_bytes` as UTF-8 text."""
    path = Path(path)
    with open_dir(path.parent, follow=True) as d:
        return d.read_text(path.name, limit=limit)


def write_atomic(
    path: str | Path,
    data: bytes | str | Callable[[IO[bytes]], Any],
    *,
    tmp: str | None = None,
    guard: Callable[[], None] | None = None,
) -> None:
    """:meth:`SafeDir.write_atomic` of ``path`` in its folder."""
    path = Path(path)
    with open_dir(path.parent) as d:
        d.write_atomic(path.name, data, tmp=tmp, guard=guard)


def append_text(
    path: str | Path, text: str, *, sync: bool = True, guard: Callable[[], None] | None = None
) -> None:
    """Append ``text`` to the regular file ``path`` (made if missing), flushed to disk.
    ``guard()`` runs right before the write, the append's moment of effect (a fencing check:
    if it raises, nothing is written)."""
    path = Path(path)
    with open_dir(path.parent) as d, d.open_append(path.name) as f:
        if guard is not None:
            guard()
        f.write(text)
        f.flush()
        if sync:
            os.fsync(f.fileno())


def lexists(path: str | Path) -> bool:
    """Something (a file, a folder, a symlink, dangling or not) holds the name ``path``."""
    return os.path.lexists(path)
