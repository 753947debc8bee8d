"""A run's end: the final evaluation (``eval.json``) and the learning curve
(``learning_curve.png``), written in that order's reverse so that a run dir holding
``eval.json`` is finished, curve included; and both read back."""

from __future__ import annotations

import io
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from smile_marl.runs import safe_files as sf

__all__ = ["MAX_EVAL", "finish_run", "plot_learning_curve", "read_final"]

MAX_EVAL = 1024 * 1024  # bytes: the largest eval.json read back


def finish_run(
    run_dir: Path,
    result: dict[str, Any],
    logger: Any,
    evals: Any,
    *,
    iteration: int,
    guard: Callable[[], None] | None = None,
) -> dict[str, Any]:
    """Record the final evaluation in ``evals.jsonl`` (unless the last iteration's evaluation,
    or one recorded before a kill, was it), close the logger, draw the curve, write ``eval.json``
    (last: a run dir holding it is finished, curve included), print the result. ``guard()``
    runs right before each file takes effect (the lease check: a run taken over writes
    nothing)."""
    last = evals.last
    if last is None or last["frames"] != result["frames"]:
        evals.record(iteration, result["frames"], result, final=True)
    logger.close()
    plot_learning_curve(run_dir, guard=guard)
    sf.write_atomic(run_dir / "eval.json", json.dumps(result, indent=2), guard=guard)
    print(
        f"{result['env']} {result['method']} seed={result['seed']}: final evaluation return "
        f"{result['mean']:.1f} ± {result['std']:.1f} over {result['episodes']} episodes "
        f"({result['frames']:,} frames)\nrun files: {run_dir}"
    )
    return result


def plot_learning_curve(run_dir: Path, *, guard: Callable[[], None] | None = None) -> None:
    """``learning_curve.png``: training episodes' returns and every evaluation, against frames
    (``guard()``: run right before the file replaces the old one, see ``finish_run``)."""
    import csv

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    text = sf.read_text(run_dir / "metrics.csv")
    rows = [r for r in csv.DictReader(io.StringIO(text, newline="")) if _number(r, "frames")]
    rows = [r for r in rows if _number(r, "charts/episodic_return")]
    fig, ax = plt.subplots(figsize=(6, 3.5))
    if rows:
        ax.plot(
            [float(r["frames"]) for r in rows],
            [float(r["charts/episodic_return"]) for r in rows],
            label="training episodes",
        )
    path = run_dir / "evals.jsonl"
    evals = _evaluations(sf.read_text(path)) if sf.lexists(path) else []
    periodic = [e for e in evals if not e["final"]]
    if periodic:
        ax.errorbar(
            [e["frames"] for e in periodic],
            [e["mean"] for e in periodic],
            yerr=[e["std"] for e in periodic],
            fmt=".",
            label="evaluations",
        )
    final = [e for e in evals if e["final"]]
    if final:
        e = final[-1]
        ax.errorbar([e["frames"]], [e["mean"]], yerr=[e["std"]], fmt="o", label="final eval")
    ax.set_xlabel("frames")
    ax.set_ylabel("episodic return")
    ax.set_title(run_dir.name, fontsize=8)
    ax.legend(fontsize=8)
    fig.tight_layout()
    png = io.BytesIO()
    fig.savefig(png, format="png", dpi=120)
    plt.close(fig)
    sf.write_atomic(run_dir / "learning_curve.png", png.getvalue(), guard=guard)


def _number(row: dict[str, Any], key: str) -> bool:
    try:
        float(row.get(key) or "")
    except (TypeError, ValueError):
        return False
    return True


def _evaluations(text: str) -> list[dict[str, Any]]:
    """The well-formed lines of ``evals.jsonl`` (a line torn by a kill, or not an evaluation,
    is skipped)."""
    out = []
    for line in text.splitlines():
        try:
            e = json.loads(line)
            float(e["frames"]), float(e["mean"]), float(e["std"]), bool(e["final"])
        except (ValueError, KeyError, TypeError, RecursionError):
            continue
        out.append(e)
    return out


def read_final(run_dir: Path) -> dict[str, Any]:
    """A finished run's ``eval.json`` (a ValueError naming it if it is not a final evaluation)."""
    path = run_dir / "eval.json"
    try:
        result = json.loads(sf.read_text(path, limit=MAX_EVAL))
        float(result["mean"]), float(result["std"]), int(result["frames"])
    except (OSError, ValueError, KeyError, TypeError, RecursionError) as err:
        raise ValueError(f"{sf.printable(str(path))}: not a final evaluation ({err})") from None
    return result
