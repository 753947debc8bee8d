"""How the command-line tools report a user's mistake: one line on stderr, exit status 2.

A storage error (a full disk or quota, a read-only mount) is reported the same way. A user
error is a ``ValueError`` whose message names the file, key, row or agent and what was
expected (the library raises them before any state changes). The console scripts wrap their work
in :func:`exit_on_user_error`; ``SMILE_DEBUG=1`` lets the exception through with its traceback.
"""

from __future__ import annotations

import errno
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = [
    "USAGE_EXIT", "UnsafeFile", "exit_on_user_error", "first_line", "one_line", "printable",
]  # fmt: skip

USAGE_EXIT = 2  # as argparse exits on a bad command line
_STORAGE = (errno.ENOSPC, errno.EDQUOT, errno.EROFS)


class UnsafeFile(OSError):
    """A file of a shared folder that is not a regular file where one is expected (a symlink, a
    FIFO, a device), or larger than a read's limit. Nothing was read from or written to it."""

    def __init__(self, path: str | Path, what: str) -> None:
        super().__init__(errno.EPERM, what, str(path))
        self.what = what

    def __str__(self) -> str:
        return f"{printable(str(self.filename))!r}: {self.what}"


def printable(text: str, *, limit: int | None = 200) -> str:
    """``text`` with every control character (newline, ESC, …) written as its escape, cut at
    ``limit`` characters (None: whole): safe in a one-line message or a log line."""
    cut = text if limit is None else text[:limit]
    out = "".join(c if c.isprintable() else repr(c)[1:-1] for c in cut)
    return out + ("…" if limit is not None and len(text) > limit else "")


def one_line(err: BaseException) -> str:
    """The error's message on one line (continuation lines joined with ' '), every other
    control character (a terminal escape from a file's name or a host's) written as its escape."""
    text = " ".join(part.strip() for part in str(err).splitlines() if part.strip())
    return printable(text, limit=None) or type(err).__name__


def first_line(err: BaseException, *, kind: bool = False) -> str:
    """The first non-empty line of the error's message (``kind``: after its type's name),
    control characters escaped: what a one-line message quotes of an error from elsewhere (a
    library's ``load_state_dict``, Ray's remote traceback)."""
    lines = [ln.strip() for ln in str(err).splitlines() if ln.strip()]
    text = lines[0] if lines else ""
    if kind or not text:
        text = f"{type(err).__name__}: {text}" if text else type(err).__name__
    return printable(text, limit=None)[:300]


@contextmanager
def exit_on_user_error(prog: str) -> Iterator[None]:
    """Turn a ``ValueError`` raised inside into ``prog: message`` and exit status 2."""
    try:
        yield
    except ValueError as err:
        if os.environ.get("SMILE_DEBUG", "") not in ("", "0"):
            raise
        print(f"{prog}: {one_line(err)}", file=sys.stderr)
        raise SystemExit(USAGE_EXIT) from None
    except UnsafeFile as err:  # a symlink, FIFO or hard link planted where a run file goes
        if os.environ.get("SMILE_DEBUG", "") not in ("", "0"):
            raise
        print(f"{prog}: refused {err} (nothing was read from or written to it)", file=sys.stderr)
        raise SystemExit(USAGE_EXIT) from None
    except OSError as err:  # a full disk or quota, a read-only mount: the storage, not the code
        if err.errno not in _STORAGE or os.environ.get("SMILE_DEBUG", "") not in ("", "0"):
            raise
        where = f" ({err.filename})" if err.filename else ""
        print(
            f"{prog}: cannot write{where}: {err.strerror}; nothing was half-written (writes are "
            "atomic); free space and run it again (a run resumes from its last checkpoint)",
            file=sys.stderr,
        )
        raise SystemExit(USAGE_EXIT) from None
