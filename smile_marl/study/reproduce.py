"""Do two exports of the same runs agree? (A run reproduced on another commit or machine.)

:func:`compare_exports` pairs the run JSONs of two folders by name and compares what a run
computed: every evaluation's frames and per-episode returns, and the final evaluation. Provenance
(commit, host, dates) and cost are allowed to differ; the numbers are not.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from smile_marl.study.records import read_record

__all__ = ["compare_exports"]


def _numbers(record: dict[str, Any]) -> dict[str, Any]:
    return {
        "frames": record["frames"],
        "evals": [(e["frames"], e["returns"]) for e in record["evals"]],
        "final": record["final"]["returns"],
    }


def _first_difference(a: dict[str, Any], b: dict[str, Any]) -> str:
    if a["frames"] != b["frames"]:
        return f"frames {a['frames']} != {b['frames']}"
    if len(a["evals"]) != len(b["evals"]):
        return f"{len(a['evals'])} evaluations != {len(b['evals'])}"
    for (fa, ra), (fb, rb) in zip(a["evals"], b["evals"]):
        if fa != fb or ra != rb:
            worst = max((abs(x - y) for x, y in zip(ra, rb)), default=float("nan"))
            return f"evaluation at {fa} frames differs (max |Δreturn| {worst:.6g})"
    return "final evaluation differs"


def compare_exports(a: str | Path, b: str | Path) -> list[tuple[str, bool, str]]:
    """``(run, identical, detail)`` for each run exported in both ``a/`` and ``b/`` (each a
    folder of ``<run>.json``), sorted by name. Raises ValueError when no run is in both."""
    a, b = Path(a), Path(b)
    for folder in (a, b):
        if not folder.is_dir():
            raise ValueError(f"export folder {str(folder)!r}: not a folder of run JSONs")
    names = sorted({p.stem for p in a.glob("*.json")} & {p.stem for p in b.glob("*.json")})
    if not names:
        raise ValueError(f"no run is exported in both {str(a)!r} and {str(b)!r}")
    out = []
    for name in names:
        ra = _numbers(read_record(a / f"{name}.json"))
        rb = _numbers(read_record(b / f"{name}.json"))
        same = ra == rb
        detail = "identical" if same else _first_difference(ra, rb)
        out.append((name, same, detail))
    return out
