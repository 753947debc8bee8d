"""A learned graph's per-step evidence, kept beside a study's run JSON so that its diagnostics
re-derive from the repository: every step's DoI matrix and posture of the first episodes of the
run's final evaluation.

Two files per run in ``<study>/doi_rows/``, written by the export (a study's
``doi_rows_episodes: k``) and never by anything else:

* ``<run>.json``: the layout (``steps`` T, ``agents`` n, ``episodes``, the posture ``labels``
  in code order), the payload's size and its SHA-256;
* ``<run>.bin.gz``: the gzip of the raw payload: ``doi`` ``[T, n, n]`` little-endian float16,
  then ``posture`` ``[T]`` uint8 (an index into ``labels``), then ``episode`` ``[T]``
  little-endian uint16.

No pickle, no object arrays: :func:`read_rows` reads both files with the run files' safety (no
symlink, no FIFO, bounded sizes), inflates at most the stated size, and checks the size and the
digest before one number is used; anything else is one ValueError naming the file.

The diagnostics a study reports for such a run are
:func:`smile_marl.study.doi.diagnostics_of_rows` of exactly these rows (the DoI rounded to float16
first), so ``python -m smile_marl.study doi --out <study>`` (:func:`smile_marl.study.doi.rederive`)
recomputes them from the files alone and compares them with the run JSONs.
"""

from __future__ import annotations

import gzip
import hashlib
import json
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from smile_marl.runs import safe_files as sf

__all__ = ["FORMAT", "DoIRows", "read_rows", "rows_of", "write_rows"]

FORMAT = "smile_marl.doi_rows/1"
MAX_STEPS = 1_000_000
MAX_AGENTS = 64
MAX_META = 64 * 1024  # bytes of the JSON


@dataclass(frozen=True)
class DoIRows:
    """``doi`` ``[T, n, n]`` float16, ``posture`` ``[T]`` str, ``episode`` ``[T]`` int."""

    doi: np.ndarray
    posture: np.ndarray
    episode: np.ndarray

    def __post_init__(self) -> None:
        T = len(self.episode)
        if self.doi.ndim != 3 or self.doi.shape[0] != T or self.doi.shape[1] != self.doi.shape[2]:
            raise ValueError(f"doi rows: doi {self.doi.shape}, expected [{T}, n, n]")
        if self.posture.shape != (T,):
            raise ValueError(f"doi rows: posture {self.posture.shape}, expected [{T}]")


def rows_of(doi: np.ndarray, posture: np.ndarray, episode: np.ndarray, *, episodes: int) -> DoIRows:
    """The steps of the first ``episodes`` episodes (by episode id), the DoI as float16."""
    episode = np.asarray(episode)
    keep = np.isin(episode, np.unique(episode)[:episodes])
    return DoIRows(
        doi=np.asarray(doi)[keep].astype(np.float16),
        posture=np.asarray(posture).astype(str)[keep],
        episode=episode[keep].astype(np.int64),
    )


def _payload(rows: DoIRows) -> tuple[bytes, list[str]]:
    labels = sorted(set(rows.posture.tolist()))
    codes = np.searchsorted(np.asarray(labels), rows.posture).astype(np.uint8)
    data = rows.doi.astype("<f2").tobytes() + codes.tobytes() + rows.episode.astype("<u2").tobytes()
    return data, labels


def write_rows(rows: DoIRows, stem: str | Path) -> tuple[Path, Path]:
    """Write ``<stem>.json`` and ``<stem>.bin.gz`` (never over an existing file)."""
    stem = Path(stem)
    meta_path, bin_path = stem.with_name(stem.name + ".json"), stem.with_name(stem.name + ".bin.gz")
    for p in (meta_path, bin_path):
        if sf.lexists(p):
            raise ValueError(f"doi rows {str(p)!r}: exists; evidence is never overwritten")
    T, n = rows.doi.shape[:2]
    if not (0 < T <= MAX_STEPS and 0 < n <= MAX_AGENTS) or rows.episode.max() > 65535:
        raise ValueError(f"doi rows: {T} steps of {n} agents is outside the format's bounds")
    data, labels = _payload(rows)
    if len(labels) > 255:
        raise ValueError("doi rows: more than 255 posture labels")
    meta = {
        "format": FORMAT,
        "steps": int(T),
        "agents": int(n),
        "episodes": len(np.unique(rows.episode)),
        "labels": labels,
        "bytes": len(data),
        "sha256": hashlib.sha256(data).hexdigest(),
    }
    stem.parent.mkdir(parents=True, exist_ok=True)
    sf.write_atomic(bin_path, gzip.compress(data, compresslevel=9, mtime=0))
    sf.write_atomic(meta_path, json.dumps(meta, indent=1, sort_keys=True) + "\n")
    return meta_path, bin_path


def read_rows(stem: str | Path) -> DoIRows:
    """The rows written by :func:`write_rows` at ``stem``, checked (module docstring)."""
    stem = Path(stem)
    meta_path, bin_path = stem.with_name(stem.name + ".json"), stem.with_name(stem.name + ".bin.gz")
    where = f"doi rows {sf.printable(str(stem))!r}"
    try:
        meta = json.loads(sf.read_text(meta_path, limit=MAX_META))
    except (OSError, ValueError) as err:
        raise ValueError(
            f"{where}: its .json is unreadable ({sf.printable(str(err))[:120]})"
        ) from None
    try:
        T, n, labels, size, digest = (meta[k] for k in ("steps", "agents", "labels", "bytes",
                                                        "sha256"))  # fmt: skip
    except (KeyError, TypeError):
        raise ValueError(
            f"{where}: its .json lacks the layout (steps, agents, labels, ...)"
        ) from None
    ok = (
        meta.get("format") == FORMAT
        and all(isinstance(v, int) and not isinstance(v, bool) for v in (T, n, size))
        and 0 < T <= MAX_STEPS
        and 0 < n <= MAX_AGENTS
        and isinstance(labels, list)
        and 0 < len(labels) <= 255
        and all(isinstance(x, str) and len(x) <= 64 for x in labels)
        and isinstance(digest, str)
    )
    if not ok or size != T * n * n * 2 + T + 2 * T:
        raise ValueError(f"{where}: its .json is not a {FORMAT} layout")
    try:
        packed = sf.read_bytes(bin_path, limit=size + size // 2 + 65536)
    except OSError as err:
        raise ValueError(
            f"{where}: its .bin.gz is unreadable ({sf.printable(str(err))[:120]})"
        ) from None
    try:  # inflate at most the stated size (a crafted file cannot make more)
        inflate = zlib.decompressobj(16 + zlib.MAX_WBITS)
        data = inflate.decompress(packed, size + 1)
    except zlib.error:
        raise ValueError(f"{where}: its .bin.gz is not gzip data") from None
    whole = inflate.eof and not inflate.unused_data and not inflate.unconsumed_tail
    if len(data) != size or not whole or hashlib.sha256(data).hexdigest() != digest:
        raise ValueError(f"{where}: its .bin.gz does not match its .json (size or SHA-256)")
    d, rest = data[: T * n * n * 2], data[T * n * n * 2 :]
    codes = np.frombuffer(rest[:T], dtype=np.uint8)
    if codes.max(initial=0) >= len(labels):
        raise ValueError(f"{where}: a posture code outside its {len(labels)} labels")
    return DoIRows(
        doi=np.frombuffer(d, dtype="<f2").reshape(T, n, n).astype(np.float16),
        posture=np.asarray(labels)[codes],
        episode=np.frombuffer(rest[T:], dtype="<u2").astype(np.int64),
    )
