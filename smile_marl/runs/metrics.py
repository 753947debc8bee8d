"""Metric logging for ``smile-train``: ``metrics.csv`` always, plus wandb, TensorBoard or none.

Metric names follow CleanRL's namespaces: ``charts/episodic_return``, ``charts/episodic_length``,
``charts/SPS``, ``charts/learning_rate``, ``losses/policy_loss``, ``losses/value_loss``,
``losses/entropy``, ``losses/approx_kl``, ``losses/clipfrac``, ``losses/explained_variance``,
``doi/row_entropy``, ``doi/off_diagonal_mass``, ``doi/links``, ``doi/prediction_error`` (PODT),
``doi/alignment_loss`` (A-PODT). Every row also has ``iteration``, ``frames`` and ``time``.

A learning rule or a DoI method of yours adds metrics of its own, in its own namespace: a rule's
``<rule>/<name>`` (``random_search/step_norm``), a method's ``doi/<method>/<name>``; they are
declared when it registers (``LearningRule(metrics=…)``, ``CoordinationModule.metrics``) and
become columns after :data:`METRICS` (:func:`check_metric_names`).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from smile_marl.runs import safe_files as sf

__all__ = ["METRICS", "EvalLog", "MetricLogger", "check_metric_names", "print_progress"]

METRICS = (
    "iteration",
    "frames",
    "time",
    "charts/episodic_return",
    "charts/episodic_length",
    "charts/episodes",
    "charts/SPS",
    "charts/learning_rate",
    "losses/policy_loss",
    "losses/value_loss",
    "losses/entropy",
    "losses/approx_kl",
    "losses/clipfrac",
    "losses/explained_variance",
    "doi/row_entropy",
    "doi/off_diagonal_mass",
    "doi/links",
    "doi/prediction_error",
    "doi/alignment_loss",
    "eval/return_mean",
    "time/collect",
    "time/update",
)


_NAME = re.compile(r"[A-Za-z0-9_]+(/[A-Za-z0-9_]+)*")


def check_metric_names(names: Any, *, namespace: str, who: str) -> tuple[str, ...]:
    """``names`` (metrics a rule or DoI method adds) as a tuple, each under ``namespace``
    (``random_search/``, ``doi/learned_static/``) and none of :data:`METRICS`; a ValueError
    naming ``who`` otherwise."""
    if isinstance(names, str) or not all(isinstance(n, str) for n in names):
        raise ValueError(f"{who}: metrics must be a tuple of names, got {names!r}")
    for name in names:
        if not name.startswith(namespace) or not _NAME.fullmatch(name) or name in METRICS:
            raise ValueError(
                f"{who}: metric {name!r} must be named {namespace}<name> (letters, digits, _ "
                "and /), in its own namespace"
            )
    if len(set(names)) != len(names):
        raise ValueError(f"{who}: metrics {list(names)} name one twice")
    return tuple(names)


def _csv_line(row: list[str]) -> str:
    out = io.StringIO(newline="")
    csv.writer(out).writerow(row)
    return out.getvalue()


class MetricLogger:
    """Writes one row per iteration to ``run_dir/metrics.csv`` and to the configured backend.

    The columns are :data:`METRICS`, then ``extra`` (the run's rule's and DoI method's own,
    :func:`check_metric_names`); a resume keeps the file's columns and refuses other ones.
    ``guard()`` runs right before each row is written (the run's lease check,
    :meth:`~smile_marl.runs.run_dir.RunLock.check`: a writer taken over writes no row)."""

    def __init__(
        self,
        run_dir: Path,
        backend: dict[str, Any],
        *,
        run_name: str,
        config: dict[str, Any],
        resume: bool,
        guard: Callable[[], None] | None = None,
        extra: tuple[str, ...] = (),
    ) -> None:
        self.path = Path(run_dir) / "metrics.csv"
        self.backend = backend.get("backend", "csv")
        self.guard = guard
        self.columns = (*METRICS, *extra)
        if not resume or not sf.lexists(self.path):
            sf.write_atomic(self.path, _csv_line(list(self.columns)), guard=guard)
        else:
            text = sf.read_text(self.path)
            header = next(csv.reader(io.StringIO(text, newline="")), [])
            if tuple(header) != self.columns:
                added = sorted(set(self.columns) ^ set(header))
                raise ValueError(
                    f"metrics file {sf.printable(str(self.path))!r}: its columns differ from "
                    f"this run's ({added}): a resume logs the metrics the run started with (the "
                    "same rule, method and plugins)"
                )
        self._wandb = self._tb = None
        if self.backend in ("wandb", "tensorboard"):  # its folder: a real one of the run dir
            sub = Path(run_dir) / self.backend
            sub.mkdir(exist_ok=True)
            sf.open_dir(sub).close()
        if self.backend == "wandb":
            import wandb

            os.environ.setdefault("WANDB_MODE", str(backend.get("mode", "offline")))
            os.environ.setdefault("WANDB_SILENT", "true")
            self._wandb = wandb.init(
                project=backend.get("project", "smile_marl"),
                name=run_name,
                dir=str(run_dir),
                config=config,
                resume="allow" if resume else None,
                id=run_name.replace("/", "-"),
            )
        elif self.backend == "tensorboard":
            from torch.utils.tensorboard import SummaryWriter

            self._tb = SummaryWriter(log_dir=str(Path(run_dir) / "tensorboard"))

    def log(self, row: dict[str, Any]) -> None:
        unknown = set(row) - set(self.columns)
        if unknown:
            raise ValueError(
                f"unknown metric(s) {sorted(unknown)}; known: {list(self.columns)} (a rule or DoI "
                "method declares its own when it registers: metrics=(...))"
            )
        line = _csv_line([_fmt(row.get(k)) for k in self.columns])
        sf.append_text(self.path, line, guard=self.guard)
        step = int(row["frames"])
        numeric = {k: float(v) for k, v in row.items() if _is_num(v) and k not in ("frames",)}
        if self._wandb is not None:
            self._wandb.log(numeric, step=step)
        if self._tb is not None:
            for k, v in numeric.items():
                self._tb.add_scalar(k, v, step)

    def truncate(self, last_iteration: int) -> None:
        """On resume: drop the rows written after the checkpoint that the run restarts from
        (and a row torn by a kill); the file is replaced atomically."""
        if not sf.lexists(self.path):
            return
        rows = list(csv.reader(io.StringIO(sf.read_text(self.path), newline="")))
        if not rows:
            return
        header = rows[0]
        keep = [header] + [
            r
            for r in rows[1:]
            if len(r) == len(header) and r[0].isdigit() and int(r[0]) <= last_iteration
        ]
        _replace_lines(self.path, keep, csv_rows=True, guard=self.guard)

    def close(self) -> None:
        if self._wandb is not None:
            self._wandb.finish()
        if self._tb is not None:
            self._tb.close()


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def _replace_lines(
    path: Path,
    lines: list[Any],
    *,
    csv_rows: bool = False,
    guard: Callable[[], None] | None = None,
) -> None:
    """Rewrite ``path`` with ``lines`` atomically (a temporary file renamed over it; ``guard()``
    right before the rename)."""
    out = io.StringIO(newline="")
    if csv_rows:
        csv.writer(out).writerows(lines)
    else:
        out.writelines(lines)
    sf.write_atomic(path, out.getvalue(), guard=guard)


class EvalLog:
    """Every deterministic evaluation of a run, one JSON line each, in ``run_dir/evals.jsonl``:
    ``{"iteration", "frames", "final", "mean", "std", "returns": [per episode]}``.

    ``every`` (frames, 0: only the final one): :meth:`due` says whether an iteration that took
    the run from ``before`` to ``after`` frames crossed a multiple of it. On a resume from
    iteration ``resume_from``, lines after it are dropped, and a final evaluation recorded at it
    (a kill before ``eval.json``) is :attr:`last`: the run's end does not record it twice.
    ``guard()`` runs right before each line is written (see :class:`MetricLogger`).
    """

    def __init__(
        self,
        run_dir: Path,
        every: int,
        *,
        resume_from: int | None = None,
        guard: Callable[[], None] | None = None,
    ) -> None:
        self.path = Path(run_dir) / "evals.jsonl"
        self.every = int(every)
        self.guard = guard
        self.last: dict[str, Any] | None = None
        if resume_from is not None and sf.lexists(self.path):
            kept, last = [], None
            for line in sf.read_text(self.path).splitlines(keepends=True):
                try:
                    rec = json.loads(line)
                    iteration = int(rec.get("iteration", 0))
                except (ValueError, TypeError, AttributeError, RecursionError):
                    continue  # a line torn by a kill, or not an evaluation
                if line.endswith("\n") and iteration <= resume_from:
                    kept.append(line)
                    last = rec
            _replace_lines(self.path, kept, guard=guard)
            if last is not None and last.get("final") is True and last["iteration"] == resume_from:
                self.last = {**last, "restored": True}

    def due(self, before: int, after: int, *, last: bool) -> bool:
        """Evaluate now: a multiple of ``every`` frames was passed, or (``every`` > 0) the run's
        last iteration, whose evaluation is then the final one."""
        if self.every <= 0:
            return False
        return last or after // self.every > before // self.every

    def record(self, iteration: int, frames: int, summary: dict[str, Any], *, final: bool) -> None:
        rec = {
            "iteration": iteration,
            "frames": frames,
            "final": final,
            "mean": summary["mean"],
            "std": summary["std"],
            "returns": summary["returns"],
        }
        sf.append_text(self.path, json.dumps(rec) + "\n", guard=self.guard)
        self.last = {**summary, "iteration": iteration}

    def final(self, frames: int, evaluate: Any) -> dict[str, Any]:
        """The run's final evaluation: the last iteration's, if it evaluated at ``frames``,
        else ``evaluate()`` (the summary :meth:`record` keeps, without its iteration). One
        recorded before a kill is evaluated again for ``eval.json``'s fields (the evaluation is
        deterministic), with the recorded numbers, and not recorded again."""
        if self.last is not None and self.last["frames"] == frames:
            if self.last.get("restored"):  # eval.json's other fields; the recorded numbers
                done = {k: self.last[k] for k in ("mean", "std", "returns")}
                return {**evaluate(), **done, "episodes": len(done["returns"])}
            return {k: v for k, v in self.last.items() if k != "iteration"}
        return evaluate()


def print_progress(it: int, total: int, frames: int, sps: float, ret: float | None) -> None:
    """The one-line progress bar on stderr (``progress=false`` turns it off)."""
    width = 24
    done = int(width * it / total)
    r = "n/a" if ret is None or not math.isfinite(ret) else f"{ret:8.1f}"
    sys.stderr.write(
        f"\r[{'#' * done}{'.' * (width - done)}] {it}/{total} frames={frames:,} "
        f"SPS={sps:,.0f} return={r}"
    )
    sys.stderr.flush()
