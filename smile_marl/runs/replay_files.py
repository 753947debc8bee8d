"""A replay buffer's rows in the run dir: raw arrays and JSON, never a pickle.

An off-policy run's checkpoint does not hold its replay buffer (up to a million transitions);
it holds the buffer's *index*: the layout of a row, how many rows were ever added, and the
chunks that hold the rows still in the buffer. Each checkpoint first writes the rows added since
the last one as a new chunk in ``<run_dir>/replay/``:

* ``<first>-<end>-<token>.bin``: the rows ``first … end-1``, field after field, each field's
  array C-contiguous (``[rows, *shape]``, little-endian), nothing else;
* ``<first>-<end>-<token>.json``: ``{"format", "first", "rows", "layout", "bytes", "sha256"}``.

Both are written atomically and never rewritten (``token`` is fresh for every chunk, so the
chunk a killed run wrote after its last checkpoint is left as it is and never read: the
resumed run writes its own). The checkpoint names its chunks with their SHA-256.

Reading takes the care of :mod:`.checkpoint`: the folder and the files are opened without
following a symlink, FIFOs and devices are refused, every size is known before a byte is read
(a ``.bin`` must hold exactly ``rows × row bytes``), the digest must match the checkpoint's, and
only numeric and bool dtypes are decoded (:data:`DTYPES`). A bad chunk is a ``ValueError`` of one
line naming the file.

Size on disk: one row of the default layout (``observation``, ``action``, ``next/observation``,
``next/reward`` as float32; ``next/terminated``, ``next/done`` as bool) is
``4·(2·S + A + 1) + 2`` bytes: 166 B on HalfCheetah (S = 17, A = 6), so 166 MB for a million
frames. Chunks are kept for every frame of a run (never deleted), so a run longer than the
buffer's capacity keeps more on disk than its buffer holds.
"""

from __future__ import annotations

import hashlib
import json
import re
import secrets
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from smile_marl.runs import safe_files as sf

__all__ = ["DTYPES", "FOLDER", "FORMAT", "Field", "layout_from_plain", "read_chunk", "write_chunk"]

FORMAT = "smile_marl.replay/1"
FOLDER = "replay"
DTYPES = ("<f2", "<f4", "<f8", "|b1", "|u1", "<i4", "<i8")  # what a chunk may hold
_MAX_JSON = 64 * 1024
_MAX_FIELDS, _MAX_DIMS, _MAX_ROW = 64, 4, 1 << 20
_NAME = re.compile(r"\A[0-9]{1,15}-[0-9]{1,15}-[0-9a-f]{16}\Z")


@dataclass(frozen=True)
class Field:
    """One field of a row: its TensorDict key (a tuple of names), numpy dtype string, shape."""

    key: tuple[str, ...]
    dtype: str
    shape: tuple[int, ...]

    @property
    def row_bytes(self) -> int:
        return int(np.dtype(self.dtype).itemsize * np.prod(self.shape, dtype=np.int64))

    def to_plain(self) -> dict[str, Any]:
        return {"key": list(self.key), "dtype": self.dtype, "shape": list(self.shape)}


def layout_from_plain(obj: Any, *, where: str) -> tuple[Field, ...]:
    """The layout a checkpoint or a chunk's JSON holds, checked; ValueError naming ``where``."""

    def bad(why: str) -> ValueError:
        return ValueError(f"{where}: layout {why}")

    if not isinstance(obj, list) or not 0 < len(obj) <= _MAX_FIELDS:
        raise bad(f"must be a list of 1 to {_MAX_FIELDS} fields")
    fields = []
    for item in obj:
        if not isinstance(item, dict) or set(item) != {"key", "dtype", "shape"}:
            raise bad("entries must be {key, dtype, shape}")
        key, dtype, shape = item["key"], item["dtype"], item["shape"]
        if not (
            isinstance(key, list)
            and 0 < len(key) <= 4
            and all(isinstance(k, str) and k.isidentifier() for k in key)
        ):
            raise bad(f"key {sf.printable(repr(key))[:80]} is not a list of 1 to 4 names")
        if dtype not in DTYPES:
            raise bad(f"dtype {sf.printable(repr(dtype))[:40]} is not one of {list(DTYPES)}")
        if not (
            isinstance(shape, list)
            and len(shape) <= _MAX_DIMS
            and all(type(n) is int and 0 < n <= _MAX_ROW for n in shape)
        ):
            raise bad(f"shape {sf.printable(repr(shape))[:80]} is not up to {_MAX_DIMS} sizes")
        fields.append(Field(tuple(key), dtype, tuple(shape)))
    if len({f.key for f in fields}) != len(fields):
        raise bad("repeats a key")
    if sum(f.row_bytes for f in fields) > _MAX_ROW:
        raise bad(f"has rows over {_MAX_ROW:,} bytes")
    return tuple(fields)


def write_chunk(
    run_dir: str | Path,
    first: int,
    arrays: Sequence[np.ndarray],
    layout: Sequence[Field],
    *,
    guard: Callable[[], None] | None = None,
) -> dict[str, Any]:
    """Write rows ``first …`` (``arrays``: one per field of ``layout``, ``[rows, *shape]``) as a
    new chunk of ``<run_dir>/replay/``; returns its checkpoint entry ``{"name", "first",
    "rows", "sha256"}``. ``guard()`` runs before each file's rename (the lease check)."""
    rows = int(arrays[0].shape[0])
    parts = []
    for f, a in zip(layout, arrays, strict=True):
        a = np.ascontiguousarray(a, dtype=np.dtype(f.dtype))
        if a.shape != (rows, *f.shape):
            raise ValueError(f"replay: field {'/'.join(f.key)} has shape {a.shape}")
        parts.append(a)
    digest = hashlib.sha256()
    for a in parts:
        digest.update(memoryview(a).cast("B"))
    name = f"{first}-{first + rows}-{secrets.token_hex(8)}"
    meta = {
        "format": FORMAT,
        "first": first,
        "rows": rows,
        "layout": [f.to_plain() for f in layout],
        "bytes": sum(a.nbytes for a in parts),
        "sha256": digest.hexdigest(),
    }

    def write(out: Any) -> None:
        for a in parts:
            out.write(memoryview(a).cast("B"))

    with sf.open_dir(run_dir) as d, d.subdir(FOLDER, create=True) as r:
        r.write_atomic(f"{name}.bin", write, guard=guard)
        r.write_atomic(f"{name}.json", json.dumps(meta, indent=1) + "\n", guard=guard)
    return {"name": name, "first": first, "rows": rows, "sha256": meta["sha256"]}


def read_chunk(
    run_dir: str | Path, entry: Any, layout: Sequence[Field], *, max_rows: int
) -> tuple[int, list[np.ndarray]]:
    """The rows of the chunk a checkpoint's ``entry`` names: ``(first, arrays)``, one array per
    field of ``layout``; a chunk of more than ``max_rows`` rows (the buffer's capacity) is
    refused unread. ValueError of one line naming the file for anything amiss."""
    if not (
        isinstance(entry, dict)
        and set(entry) == {"name", "first", "rows", "sha256"}
        and isinstance(entry["name"], str)
        and _NAME.match(entry["name"])
        and type(entry["first"]) is int
        and type(entry["rows"]) is int
        and 0 < entry["rows"] <= max_rows
        and entry["first"] >= 0
        and isinstance(entry["sha256"], str)
    ):
        raise ValueError(f"replay index: a malformed chunk entry {sf.printable(repr(entry))[:120]}")
    name, first, rows = entry["name"], entry["first"], entry["rows"]
    where = f"replay chunk {sf.printable(str(Path(run_dir) / FOLDER / name))!r}"
    row_bytes = sum(f.row_bytes for f in layout)
    size = rows * row_bytes
    try:
        with sf.open_dir(run_dir, follow=True) as d, d.subdir(FOLDER) as r:
            meta_text = r.read_text(f"{name}.json", limit=_MAX_JSON)
            raw = r.read_bytes(f"{name}.bin", limit=size)
    except FileNotFoundError:
        raise ValueError(f"{where}: missing (the checkpoint names it)") from None
    except sf.UnsafeFile as err:
        raise ValueError(f"{where}: {err.what}") from None
    except OSError as err:
        raise ValueError(f"{where}: unreadable ({err.strerror})") from None
    try:
        meta = json.loads(meta_text)
    except ValueError:
        raise ValueError(f"{where}.json: not JSON") from None
    want = {
        "format": FORMAT,
        "first": first,
        "rows": rows,
        "layout": [f.to_plain() for f in layout],
        "bytes": size,
        "sha256": entry["sha256"],
    }
    if meta != want:
        differ = sorted(k for k in want if not isinstance(meta, dict) or meta.get(k) != want[k])
        raise ValueError(f"{where}.json: does not match the checkpoint ({', '.join(differ)})")
    if len(raw) != size:
        raise ValueError(f"{where}.bin: {len(raw):,} bytes, expected {size:,}")
    if hashlib.sha256(raw).hexdigest() != entry["sha256"]:
        raise ValueError(f"{where}.bin: its SHA-256 does not match the checkpoint's")
    arrays, at = [], 0
    for f in layout:
        dtype = np.dtype(f.dtype)
        n = rows * f.row_bytes
        flat = np.frombuffer(raw, dtype, n // dtype.itemsize, at)
        arrays.append(flat.reshape(rows, *f.shape).copy())
        at += n
    return first, arrays
