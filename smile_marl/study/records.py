"""A study's run records (``docs/study/runs/<env>__<method>__<seed>.json``), read and checked.

The records are the study's raw evidence: every table and plot is derived from them, so a record
that is not what :func:`~smile_marl.study.export.export_run` writes (a field missing, a string
where a number goes, not JSON, a FIFO or a huge file in its place) is one ValueError naming the
file and the field, before anything is computed from it.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from smile_marl.runs import safe_files as sf

__all__ = ["MAX_RECORD", "read_record"]

MAX_RECORD = 64 * 1024 * 1024  # bytes (a run's record holds its config and every evaluation)


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _returns(value: Any, where: str) -> list[float]:
    if not isinstance(value, list) or not value or not all(_number(v) for v in value):
        raise ValueError(f"{where}: expected a non-empty list of finite returns")
    return value


def read_record(path: str | Path) -> dict[str, Any]:
    """The run record at ``path``, checked: ``env``, ``method`` (strings), ``seed``, ``frames``
    (whole numbers >= 0), ``final`` (``mean`` and ``returns``) and ``evals`` (each ``frames``,
    ``final`` and ``returns``)."""
    path = Path(path)
    where = f"run file {sf.printable(str(path))!r}"
    try:
        r = json.loads(sf.read_text(path, limit=MAX_RECORD))
    except OSError as err:
        raise ValueError(f"{where}: unreadable ({err})") from None
    except (ValueError, RecursionError):
        raise ValueError(f"{where}: not JSON") from None
    if not isinstance(r, dict):
        raise ValueError(f"{where}: expected a JSON object")
    for key in ("env", "method"):
        if not isinstance(r.get(key), str):
            raise ValueError(f"{where}: {key} must be a string, got {r.get(key)!r}")
    for key in ("seed", "frames"):
        v = r.get(key)
        if not isinstance(v, int) or isinstance(v, bool) or v < 0:
            raise ValueError(f"{where}: {key} must be a whole number >= 0, got {v!r}")
    final = r.get("final")
    if not isinstance(final, dict) or not _number(final.get("mean")):
        raise ValueError(f"{where}: final must hold the final evaluation's mean and returns")
    _returns(final.get("returns"), f"{where}: final.returns")
    evals = r.get("evals")
    if not isinstance(evals, list):
        raise ValueError(f"{where}: evals must be a list of evaluations")
    for k, e in enumerate(evals):
        at = f"{where}: evals[{k}]"
        if not isinstance(e, dict) or not isinstance(e.get("frames"), int):
            raise ValueError(f"{at}: expected an evaluation with whole-number frames")
        if not isinstance(e.get("final"), bool):
            raise ValueError(f"{at}: final must be true or false")
        _returns(e.get("returns"), f"{at}.returns")
    return r
