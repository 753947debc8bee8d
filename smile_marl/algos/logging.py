"""Metric logging for ``smile-train``: ``metrics.csv`` always, plus wandb, TensorBoard or none.

Metric names follow CleanRL's namespaces: ``charts/episodic_return``, ``charts/episodic_length``,
``charts/SPS``, ``charts/learning_rate``, ``losses/policy_loss``, ``losses/value_loss``,
``losses/entropy``, ``losses/approx_kl``, ``losses/clipfrac``, ``losses/explained_variance``,
``doi/row_entropy``, ``doi/off_diagonal_mass``, ``doi/links``, ``doi/prediction_error`` (PODT),
``doi/alignment_loss`` (A-PODT). Every row also has ``iteration``, ``frames`` and ``time``.
"""

from __future__ import annotations

import csv
import math
import os
from pathlib import Path
from typing import Any

__all__ = ["METRICS", "MetricLogger"]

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


class MetricLogger:
    """Writes one row per iteration to ``run_dir/metrics.csv`` and to the configured backend."""

    def __init__(
        self,
        run_dir: Path,
        backend: dict[str, Any],
        *,
        run_name: str,
        config: dict[str, Any],
        resume: bool,
    ) -> None:
        self.path = Path(run_dir) / "metrics.csv"
        self.backend = backend.get("backend", "csv")
        if not resume or not self.path.exists():
            with open(self.path, "w", newline="") as f:
                csv.writer(f).writerow(METRICS)
        self._wandb = self._tb = None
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
        unknown = set(row) - set(METRICS)
        if unknown:
            raise ValueError(f"unknown metric(s) {sorted(unknown)}; known: {list(METRICS)}")
        with open(self.path, "a", newline="") as f:
            csv.writer(f).writerow([_fmt(row.get(k)) for k in METRICS])
            f.flush()
            os.fsync(f.fileno())
        step = int(row["frames"])
        numeric = {k: float(v) for k, v in row.items() if _is_num(v) and k not in ("frames",)}
        if self._wandb is not None:
            self._wandb.log(numeric, step=step)
        if self._tb is not None:
            for k, v in numeric.items():
                self._tb.add_scalar(k, v, step)

    def truncate(self, last_iteration: int) -> None:
        """On resume: drop rows written after the checkpoint that the run restarts from."""
        if not self.path.exists():
            return
        with open(self.path, newline="") as f:
            rows = list(csv.reader(f))
        keep = [rows[0]] + [r for r in rows[1:] if r and int(r[0]) <= last_iteration]
        with open(self.path, "w", newline="") as f:
            csv.writer(f).writerows(keep)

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
