"""Checkpoints that load without running code: tensors and plain containers only.

A checkpoint is a dict saved with ``torch.save`` and read back with
``torch.load(..., weights_only=True)``, which refuses every pickled object but tensors, ``torch``
sizes/dtypes/devices and plain Python containers and numbers. What the trainers keep that is not
one of those is encoded by :func:`encode` before saving and restored by :func:`decode` after a
safe load:

* a numpy array → ``{"__ndarray__": {"dtype": "<f8", "shape": [...], "data": uint8 tensor}}`` (its
  bytes, so every dtype round-trips bit for bit; object arrays are refused);
* a numpy scalar → the Python number it holds (``float(np.float64)`` is exact);
* a ``TensorDict`` → ``{"__tensordict__": {"batch_size": [...], "fields": {key: ...}}}``.

Every checkpoint carries ``"format": FORMAT``. Checkpoints of format 1 (older than smile_marl
0.1.0: pickled numpy arrays and TensorDicts) are refused by :func:`load_checkpoint`, naming the
0.1 command that converts them.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from smile_marl.errors import first_line
from smile_marl.runs import safe_files as sf

__all__ = ["FORMAT", "decode", "encode", "load_checkpoint", "save_checkpoint"]

FORMAT = "smile_marl.checkpoint/2"
_ND, _TD = "__ndarray__", "__tensordict__"
_V1_MARKERS = ("numpy", "tensordict", "_codecs")  # the globals format-1 checkpoints hold


def encode(obj: Any) -> Any:
    """``obj`` with numpy arrays, numpy scalars and TensorDicts made safe-loadable (see module)."""
    import torch

    if isinstance(obj, np.ndarray):
        if obj.dtype.hasobject:
            raise ValueError(f"checkpoint: cannot store an object array ({obj.dtype})")
        a = np.ascontiguousarray(obj)
        data = torch.from_numpy(a.view(np.uint8).reshape(-1).copy())
        return {_ND: {"dtype": a.dtype.str, "shape": list(a.shape), "data": data}}
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, torch.Tensor):
        return obj
    if _is_tensordict(obj):
        fields = {k: encode(v) for k, v in obj.items()}
        return {_TD: {"batch_size": list(obj.batch_size), "fields": fields}}
    if isinstance(obj, dict):
        return {k: encode(v) for k, v in obj.items()}
    if isinstance(obj, tuple):
        return tuple(encode(v) for v in obj)
    if isinstance(obj, list):
        return [encode(v) for v in obj]
    return obj


def decode(obj: Any) -> Any:
    """The inverse of :func:`encode`, on what a safe load returned."""
    if isinstance(obj, dict):
        if set(obj) == {_ND}:
            spec = obj[_ND]
            dtype = np.dtype(spec["dtype"])
            if dtype.hasobject:
                raise ValueError(f"an array of dtype {dtype} (objects are never loaded)")
            raw = spec["data"].numpy().tobytes()
            return np.frombuffer(raw, dtype=dtype).reshape(spec["shape"]).copy()
        if set(obj) == {_TD}:
            from tensordict import TensorDict

            spec = obj[_TD]
            fields = {k: decode(v) for k, v in spec["fields"].items()}
            return TensorDict(fields, batch_size=spec["batch_size"])
        return type(obj)((k, decode(v)) for k, v in obj.items())
    if isinstance(obj, tuple):
        return tuple(decode(v) for v in obj)
    if isinstance(obj, list):
        return [decode(v) for v in obj]
    return obj


def _is_tensordict(obj: Any) -> bool:
    try:
        from tensordict import TensorDictBase
    except ImportError:  # pragma: no cover - tensordict comes with torchrl
        return False
    return isinstance(obj, TensorDictBase)


def save_checkpoint(
    state: dict[str, Any], path: str | Path, *, guard: Callable[[], None] | None = None
) -> None:
    """Write ``state`` (encoded, with its format) to ``path`` atomically: a temporary file,
    flushed to disk, then renamed over ``path``, so a kill at any moment leaves the previous
    checkpoint or the new one, never a torn file. ``guard()`` runs right before the rename (the
    lease check: a writer taken over while it wrote replaces nothing)."""
    import torch

    path = Path(path)
    payload = {"format": FORMAT, **encode(state)}
    sf.write_atomic(path, lambda f: torch.save(payload, f), guard=guard)


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Read a checkpoint with ``torch.load(weights_only=True)`` and decode it.

    Raises:
        ValueError: one line naming the file and why: missing, not a checkpoint, holding
            objects a safe load refuses (a crafted payload never runs), or of the old format 1.
    """
    import torch

    path = Path(path)
    where = f"checkpoint {sf.printable(str(path))!r}"
    try:  # never through a symlink, never a FIFO (which would hang the load)
        with sf.open_dir(path.parent, follow=True) as d:
            fd = d.open_fd(path.name)
    except FileNotFoundError:
        raise ValueError(f"{where}: no such file") from None
    except sf.UnsafeFile as err:
        raise ValueError(f"{where}: {err.what}") from None
    except OSError as err:
        raise ValueError(f"{where}: unreadable ({err.strerror})") from None
    try:
        with warnings.catch_warnings(), os.fdopen(fd, "rb") as f:
            warnings.filterwarnings("ignore", message="Detected pickle protocol")
            raw = torch.load(f, map_location="cpu", weights_only=True)
    except Exception as err:  # noqa: BLE001 - every unreadable file is the same user error
        why = _why(err)
        if "Unsupported global" in why and any(f"GLOBAL {m}" in why for m in _V1_MARKERS):
            raise ValueError(
                f"checkpoint {str(path)!r}: a checkpoint of format 1 (older than smile_marl "
                "0.1.0: pickled objects), not loaded, since unpickling can run code; if you "
                "trust it, convert it with smile_marl 0.1 (pip install 'smile-marl==0.1.*'; "
                f"python -m smile_marl.algos.checkpoint upgrade {path})"
            ) from None
        raise ValueError(f"checkpoint {str(path)!r}: refused by the safe load ({why})") from None
    if not isinstance(raw, dict) or raw.get("format") != FORMAT:
        got = raw.get("format") if isinstance(raw, dict) else type(raw).__name__
        raise ValueError(
            f"checkpoint {str(path)!r}: not a smile_marl checkpoint (format {got!r}, expected "
            f"{FORMAT!r})"
        )
    try:
        return decode({k: v for k, v in raw.items() if k != "format"})
    except (ValueError, TypeError, KeyError, AttributeError, RuntimeError) as err:
        raise ValueError(f"{where}: malformed ({first_line(err)})") from None


def _why(err: Exception) -> str:
    """The line of torch's (long) message that says what was refused."""
    lines = [ln.strip() for ln in str(err).splitlines() if ln.strip()]
    for ln in lines:
        if "Unsupported global" in ln or "Unsupported operand" in ln:
            ln = ln[ln.index("Unsupported") :]
            for cut in (". Please use", " Use `"):
                ln = ln.split(cut)[0]
            return ln.rstrip(".")
    for ln in lines:
        if not ln.startswith("Weights only load failed"):
            return ln[:200]
    return (lines[0] if lines else type(err).__name__)[:200]
