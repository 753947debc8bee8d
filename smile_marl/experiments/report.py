"""Aggregation of a grid's runs: final returns with bootstrap CIs, curves with bands, costs.

:func:`collect` reads every ``<root>/<env>__<method>__<seed>`` run dir (``eval.json``,
``metrics.csv``) and, with ``published=``, the runs an earlier report already published there
(``final_returns.csv`` and ``curves/``) that ``root`` no longer holds: the published results are
an archive that a fresh checkout, whose ``runs/`` is empty, keeps adding to.
:func:`write_results` writes into ``out`` (``docs/results/`` by default), from the finished runs
only, so that what it writes is a function of what it publishes: a fresh clone's report
regenerates the same tables and plots (runs in progress: ``smile-grid status``):

=========================  ===================================================================
file                       what
=========================  ===================================================================
``final_returns.csv``      one row per finished run: ``env, method, seed, frames, return``
                           (the mean deterministic evaluation return at the end)
``curves/<run>.csv``       per finished run, per iteration: ``frames, episodic_return`` (training
                           episodes), ``sps`` and ``update_s`` (the run's cost), and
                           ``doi_row_entropy`` (how far the learned graph is from uniform)
``curves_<env>.png``       training return against frames per method (the grid's methods, not
                           its probes: ``curve_methods``): the mean over seeds and a 95%
                           bootstrap band of that mean
``final_returns.png``      the final return per method and robot, with 95% bootstrap CIs
``README.md``              the tables: per env × method, seeds, the frames the runs ended at,
                           mean and 95% CI of the final return, the return at fixed frame
                           budgets (equal-frames comparisons across budgets), frames/s, seconds per
                           update and the DoI row entropy at the end; paired comparisons of
                           ``apodt`` with the others; the plots; and a hand-written
                           ``## Reading`` section, kept on regeneration
=========================  ===================================================================

Intervals are TorchRL's :func:`~torchrl.collectors.bootstrap_estimate` (percentile bootstrap of the
mean over seeds, 10,000 resamples, fixed generator); comparisons are
:func:`~torchrl.collectors.paired_comparison` over the seeds both methods finished (seed ``k`` of
one paired with seed ``k`` of the other: same env seeds).
"""

from __future__ import annotations

import csv
import io
import json
import math
import warnings
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from smile_marl.runs import safe_files as sf

__all__ = [
    "RunResult",
    "collect",
    "final_ci",
    "load_published",
    "published_rows",
    "write_results",
]

BUDGETS = (250_000, 500_000, 1_000_000)


@dataclass
class RunResult:
    env: str
    method: str
    seed: int
    run_dir: Path
    eval: dict[str, Any] | None
    frames: np.ndarray  # per iteration
    returns: np.ndarray  # training episodic return per iteration (NaN: no episode ended)
    sps: np.ndarray
    update_s: np.ndarray
    row_entropy: np.ndarray  # the DoI rows' mean entropy per iteration (NaN: no graph or unknown)

    @property
    def name(self) -> str:
        return f"{self.env}__{self.method}__{self.seed}"

    @property
    def finished(self) -> bool:
        return self.eval is not None

    def curve_at(self, budgets: np.ndarray) -> np.ndarray:
        """Training return at each frame budget: the mean of the last 5 logged returns up to it
        (NaN past the run's end)."""
        out = np.full(len(budgets), np.nan)
        ok = np.isfinite(self.returns)
        for k, b in enumerate(budgets):
            sel = ok & (self.frames <= b)
            if sel.any() and self.frames.max() >= b * 0.99:
                out[k] = float(self.returns[sel][-5:].mean())
        return out


def _float(v: str) -> float:
    try:
        return float(v) if v not in ("", None) else math.nan
    except ValueError:
        return math.nan


def _parse_name(name: str) -> tuple[str, str, int] | None:
    parts = name.split("__")
    if len(parts) != 3 or not parts[2].isdigit():
        return None
    return parts[0], parts[1], int(parts[2])


_TABLE_COLUMNS = {"env", "method", "seed", "frames", "return"}
_RUN_COLUMNS = (  # metrics.csv
    "frames",
    "charts/episodic_return",
    "charts/SPS",
    "time/update",
    "doi/row_entropy",
)
_CURVE_COLUMNS = ("frames", "episodic_return", "sps", "update_s", "doi_row_entropy")  # curves/
_CURVE_FORMATS = ("d", ".4f", ".1f", ".4f", ".4f")  # how curves/ writes them


def _published(v: str, fmt: str) -> float:
    """``v`` as ``curves/`` publishes it (rounded to ``fmt``), so that a report from the run
    dirs and one from the published curves alone (a fresh clone) compute the same numbers."""
    x = _float(v)
    if math.isnan(x):
        return x
    return float(int(x)) if fmt == "d" else float(format(x, fmt))


def _read_result(
    env: str,
    method: str,
    seed: int,
    run_dir: Path,
    ev: dict[str, Any] | None,
    path: Path,
    columns: tuple[str, ...],
) -> RunResult:
    """A :class:`RunResult` from a per-iteration CSV at ``path`` (empty where missing) whose
    frames, return, frames/s, s/update and DoI row entropy columns are named ``columns`` (a
    column the file lacks reads as NaN)."""
    rows: list[dict[str, str]] = []
    if sf.lexists(path):
        try:
            rows = list(csv.DictReader(io.StringIO(sf.read_text(path), newline="")))
        except (OSError, csv.Error) as err:
            raise ValueError(
                f"metrics file {sf.printable(str(path))!r}: unreadable ({err})"
            ) from None
    frames, returns, sps, update_s, entropy = (
        np.array([_published(r.get(name, ""), fmt) for r in rows], dtype=np.float64)
        for name, fmt in zip(columns, _CURVE_FORMATS)
    )
    return RunResult(env, method, seed, run_dir, ev, frames, returns, sps, update_s, entropy)


def published_rows(out: str | Path, *, table: str = "final_returns.csv") -> list[dict[str, str]]:
    """The rows of ``<out>/<table>`` (none: empty), each checked: a ValueError names
    the file and row (its line) of a table without the expected columns, a bad env or method
    name, a seed or frames that is not a non-negative int, or a return that is not a finite
    number (a NaN return is not a finished run)."""
    from smile_marl.experiments.names import check_name

    table_path = Path(out) / table
    if not table_path.is_file():
        return []
    table = table_path
    try:
        with open(table, newline="") as f:
            rows = list(csv.DictReader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise ValueError(f"results table {str(table)!r}: unreadable ({err})") from None
    if rows and not _TABLE_COLUMNS <= set(rows[0]):
        raise ValueError(
            f"{str(table)!r}: expected columns {sorted(_TABLE_COLUMNS)}, got {sorted(rows[0])}"
        )
    for line, row in enumerate(rows, start=2):
        where = f"results table {str(table)!r} line {line}"
        if None in row or any(row.get(k) is None for k in _TABLE_COLUMNS):
            raise ValueError(f"{where}: expected {len(rows[0])} columns")
        check_name(row["env"], f"{where}: env")
        check_name(row["method"], f"{where}: method")
        for key in ("seed", "frames"):
            if not row[key].isdigit():
                raise ValueError(f"{where}: {key} {row[key]!r}: expected a non-negative int")
        value = _float(row["return"])
        if not math.isfinite(value):
            raise ValueError(f"{where}: return {row['return']!r}: expected a finite number")
    return rows


def load_published(out: str | Path) -> list[RunResult]:
    """The finished runs an earlier :func:`write_results` published in ``out``: one per row of
    ``final_returns.csv``, with its curve from ``curves/<run>.csv`` (empty where missing).

    Raises ValueError for a ``final_returns.csv`` without the expected columns.
    """
    results = []
    for row in published_rows(out):
        env, method, seed = row["env"], row["method"], int(row["seed"])
        path = Path(out) / "curves" / f"{env}__{method}__{seed}.csv"
        ev = {"mean": float(row["return"]), "frames": int(row["frames"])}
        results.append(_read_result(env, method, seed, path, ev, path, _CURVE_COLUMNS))
    return results


def collect(root: str | Path, *, published: str | Path | None = None) -> list[RunResult]:
    """Every run dir under ``root`` named ``<env>__<method>__<seed>``, plus (``published=``) the
    finished runs published in that folder that ``root`` holds no finished run of.

    A missing ``root`` is an error unless ``published`` is given (a fresh checkout)."""
    results = []
    root = Path(root)
    if not root.is_dir() and published is None:
        raise ValueError(f"runs root {str(root)!r}: not a folder")
    dirs = sorted(p for p in root.iterdir() if p.is_dir()) if root.is_dir() else []
    for d in dirs:
        parsed = _parse_name(d.name)
        if parsed is None:
            continue
        ev = _read_eval(d / "eval.json") if (d / "eval.json").is_file() else None
        results.append(_read_result(*parsed, d, ev, d / "metrics.csv", _RUN_COLUMNS))
    if published is not None:
        have = {r.name for r in results if r.finished}
        old = [r for r in load_published(published) if r.name not in have]
        replaced = {o.name for o in old}  # unfinished run dirs of published runs give way
        results = [r for r in results if r.finished or r.name not in replaced]
        results = sorted(results + old, key=lambda r: (r.env, r.method, r.seed))
    return results


def _read_eval(path: Path) -> dict[str, Any]:
    """A run's ``eval.json``; a ValueError naming it if it is not one."""
    try:
        ev = json.loads(sf.read_text(path, limit=1 << 20))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as err:
        raise ValueError(f"eval file {str(path)!r}: unreadable ({err})") from None
    if not isinstance(ev, dict) or not isinstance(ev.get("frames"), int) or "mean" not in ev:
        raise ValueError(f"eval file {str(path)!r}: expected a smile-train eval.json")
    return ev


def final_ci(values: list[float], *, seed: int = 0) -> tuple[float, float, float]:
    """(mean, 95% CI low, high) of ``values`` over seeds by TorchRL's bootstrap."""
    import torch
    from torchrl.collectors import bootstrap_estimate

    if len(values) == 0:
        return math.nan, math.nan, math.nan
    if len(values) == 1:
        return values[0], math.nan, math.nan
    g = torch.Generator().manual_seed(seed)
    r = bootstrap_estimate(
        torch.tensor(values, dtype=torch.float64),
        statistic="mean",
        num_resamples=10_000,
        generator=g,
    )
    return float(r["estimate"]), float(r["ci_low"]), float(r["ci_high"])


def _paired(first: dict[int, float], second: dict[int, float]) -> dict[str, float] | None:
    import torch
    from torchrl.collectors import paired_comparison

    seeds = sorted(set(first) & set(second))
    if len(seeds) < 2:
        return None
    a = torch.tensor([first[s] for s in seeds], dtype=torch.float64)
    b = torch.tensor([second[s] for s in seeds], dtype=torch.float64)
    r = paired_comparison(a, b, num_resamples=10_000, generator=torch.Generator().manual_seed(0))
    return {
        "seeds": len(seeds),
        "difference": float(r["estimate"]),
        "ci_low": float(r["ci_low"]),
        "ci_high": float(r["ci_high"]),
        "p_improvement": float(r["probability_of_improvement"]),
    }


def _nan_stat(fn: Any, values: np.ndarray, **kw: Any) -> Any:
    """``np.nanmean``/``np.nanmedian`` without the warning for all-NaN input (it gives NaN)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return fn(values, **kw)


def _last_finite(x: np.ndarray) -> float:
    ok = x[np.isfinite(x)]
    return float(ok[-1]) if len(ok) else math.nan


def _fmt(x: float, digits: int = 0) -> str:
    return "–" if not math.isfinite(x) else f"{x:.{digits}f}"


def _fmt_frames(frames: list[int]) -> str:
    """The frame budget that runs ended at, to two figures: ``1.0M``, ``300k``; a range
    (``300k–1.0M``) where the seeds' budgets differ by more than rounding."""

    def one(n: float) -> str:
        return f"{n / 1e6:.1f}M" if n >= 995_000 else f"{n / 1e3:.0f}k"

    labels = list(dict.fromkeys(one(n) for n in sorted(frames)))  # distinct, smallest first
    return labels[0] if len(labels) == 1 else f"{labels[0]}–{labels[-1]}"


def write_results(
    results: list[RunResult],
    out: str | Path,
    *,
    methods_order: list[str] | None = None,
    reference: str = "apodt",
    title: str = "The comparison: final returns, curves, costs",
    source: str = "`smile-grid run` (`configs/grid/paper.yml`)",
    curve_methods: list[str] | None = None,
) -> str:
    """Write the files listed in the module docstring; returns the README's tables.

    ``title`` and ``source`` (what produced the runs) head the README. ``curve_methods``: the
    methods drawn in ``curves_<env>.png`` (default, or when none of them is in the methods
    order: every method); the tables, the final-return chart and ``curves/`` hold every method."""
    out = Path(out)
    (out / "curves").mkdir(parents=True, exist_ok=True)
    # finished runs only: what is published is then a function of the published rows and
    # curves, and a fresh clone's `smile-grid report` regenerates it as it is (runs in progress:
    # `smile-grid status`, and each run dir's own learning_curve.png)
    results = [r for r in results if r.finished]
    with open(out / "final_returns.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["env", "method", "seed", "frames", "return"])
        for r in sorted(results, key=lambda r: (r.env, r.method, r.seed)):
            w.writerow([r.env, r.method, r.seed, r.eval["frames"], f"{r.eval['mean']:.4f}"])

    def cell(x: float, fmt: str) -> str:
        return "" if math.isnan(x) else format(int(x) if fmt == "d" else x, fmt)

    curves = {r.name: r for r in results if len(r.frames)}
    for stale in (out / "curves").glob("*.csv"):  # runs no longer in the table
        if _parse_name(stale.stem) is not None and stale.stem not in curves:
            stale.unlink()
    for r in curves.values():
        cols = (r.frames, r.returns, r.sps, r.update_s, r.row_entropy)
        rows = [[cell(x, fmt) for x, fmt in zip(values, _CURVE_FORMATS)] for values in zip(*cols)]
        path = out / "curves" / f"{r.name}.csv"
        tmp = path.with_suffix(".csv.tmp")  # a curve may be the one being read: write, then move
        with open(tmp, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(list(_CURVE_COLUMNS))
            w.writerows(rows)
        tmp.replace(path)

    envs = sorted({r.env for r in results})
    seen = {r.method for r in results}
    order = [m for m in (methods_order or []) if m in seen] + sorted(
        seen - set(methods_order or [])
    )
    lines = [
        "| env | method | seeds | frames | final return: mean [95% CI] | "
        + " | ".join(f"at {b // 1000}k" for b in BUDGETS)
        + " | frames/s | s/update | DoI row entropy |",
        "| --- | --- | --- | --- | --- | "
        + " | ".join("---" for _ in BUDGETS)
        + " | --- | --- | --- |",
    ]
    finals: dict[tuple[str, str], dict[int, float]] = {}
    cis: dict[tuple[str, str], tuple[float, float, float]] = {}  # final_ci of each
    budgets: dict[tuple[str, str], str] = {}  # the frames the final returns are at
    for env in envs:
        for m in order:
            runs = [r for r in results if r.env == env and r.method == m]
            if not runs:
                continue
            done = {r.seed: float(r.eval["mean"]) for r in runs}
            finals[(env, m)] = done
            budgets[(env, m)] = _fmt_frames([int(r.eval["frames"]) for r in runs])
            mean, lo, hi = cis[(env, m)] = final_ci(list(done.values()))
            at = np.array([r.curve_at(np.array(BUDGETS, dtype=float)) for r in runs])
            budget_means = [_nan_stat(np.nanmean, c) for c in at.T]
            sps = _nan_stat(np.nanmedian, np.concatenate([r.sps[1:] for r in runs]))
            upd = _nan_stat(np.nanmedian, np.concatenate([r.update_s[1:] for r in runs]))
            ends = [_last_finite(r.row_entropy) for r in runs]
            ent = _nan_stat(np.nanmean, np.array(ends, dtype=float))  # (0 for no graph: none)
            ci = f"{_fmt(mean)} [{_fmt(lo)}, {_fmt(hi)}]"
            lines.append(
                f"| {env} | {m} | {len(done)} | {budgets[(env, m)]} | {ci} | "
                + " | ".join(_fmt(x) for x in budget_means)
                + f" | {_fmt(sps)} | {_fmt(upd, 3)} | {'' if ent == 0 else _fmt(ent, 2)} |"
            )
    comp = [
        f"| env | {reference} − method | seeds | frames | difference [95% CI] | "
        f"P({reference} > method) |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for env in envs:
        ref = finals.get((env, reference))
        if not ref:
            continue
        for m in order:
            if m == reference or (env, m) not in finals:
                continue
            p = _paired(ref, finals[(env, m)])
            if p is None:
                continue
            a, b = budgets[(env, reference)], budgets[(env, m)]
            comp.append(
                f"| {env} | {m} | {p['seeds']} | {a if a == b else f'{a} vs {b}'} | "
                f"{p['difference']:.0f} "
                f"[{p['ci_low']:.0f}, {p['ci_high']:.0f}] | {p['p_improvement']:.2f} |"
            )
    text = (
        "Final return: the mean over seeds of each run's deterministic evaluation at the end "
        "(5 episodes), with a 95% percentile-bootstrap CI of that mean (TorchRL "
        "`bootstrap_estimate`, 10,000 resamples), at the frames the runs ended at (`frames`: a "
        "method budgeted otherwise is compared at its own budget, and its `at Nk` columns compare "
        "it at equal frames); `at Nk`: the training episode return around N frames, mean over "
        "seeds; frames/s and s/update: medians over iterations.\n\n"
        + "\n".join(lines)
        + "\n"
        + (  # no reference method among the runs: no comparisons
            "\nPaired by seed (TorchRL `paired_comparison`):\n\n" + "\n".join(comp) + "\n"
            if len(comp) > 2
            else ""
        )
    )
    md = out / "README.md"
    old = md.read_text() if md.exists() else ""
    reading = (
        old[old.index("## Reading") :] if "## Reading" in old else "## Reading\n\n(to write)\n"
    )
    plots = "".join(f"![{e}](curves_{e}.png)\n\n" for e in envs) + (
        "![final returns](final_returns.png)\n\n"
    )
    md.write_text(
        f"# {title}\n\n"
        f"Generated by `smile-grid report` from the runs of {source}; per-run rows in "
        "`final_returns.csv`, per-run curves in `curves/`.\n\n" + text + "\n" + plots + reading
    )
    drawn = [m for m in order if m in (curve_methods or [])] or order
    _plots(results, finals, cis, budgets, envs, order, drawn, out)
    return text


def _plots(
    results: list[RunResult],
    finals: dict[tuple[str, str], dict[int, float]],
    cis: dict[tuple[str, str], tuple[float, float, float]],
    budgets: dict[tuple[str, str], str],
    envs: list[str],
    order: list[str],
    drawn: list[str],
    out: Path,
) -> None:
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    colours = _colours(order, drawn)
    for env in envs:
        fig = Figure(figsize=(7, 4.2), dpi=120)
        ax = fig.add_subplot(1, 1, 1)
        top = max((r.frames.max() for r in results if r.env == env and len(r.frames)), default=0)
        grid = np.linspace(0, max(top, 1), 60)
        for m in drawn:
            runs = [r for r in results if r.env == env and r.method == m and len(r.frames) > 1]
            if not runs:
                continue
            curves = np.array([_interp(r, grid) for r in runs])
            mean = _nan_stat(np.nanmean, curves, axis=0)
            lo, hi = _band(curves)
            ax.plot(grid, mean, color=colours[m], label=f"{m} ({len(runs)})", lw=1.4)
            ax.fill_between(grid, lo, hi, color=colours[m], alpha=0.15, lw=0)
        ax.set_xlabel("frames")
        ax.set_ylabel("training episode return")
        ax.set_title(f"{env}: mean over seeds, 95% bootstrap band", fontsize=10)
        ax.legend(fontsize=7, ncol=2)
        fig.tight_layout()
        fig.savefig(out / f"curves_{env}.png")

    # horizontal bars, a panel per robot in two columns: the method names stay readable
    # however many methods there are
    most = max((sum(1 for m in order if finals.get((e, m))) for e in envs), default=1)
    cols = min(2, max(1, len(envs)))
    rows = math.ceil(max(1, len(envs)) / cols)
    fig = Figure(figsize=(6.2 * cols, rows * (0.9 + 0.2 * most)), dpi=120)
    for k, env in enumerate(envs):
        ax = fig.add_subplot(rows, cols, k + 1)
        names = [m for m in order if finals.get((env, m))]
        # a method budgeted otherwise than most says so beside its name
        common = Counter(budgets[(env, m)] for m in names).most_common(1)
        usual = common[0][0] if common else ""
        ticks = [m if budgets[(env, m)] == usual else f"{m} ({budgets[(env, m)]})" for m in names]
        for i, m in enumerate(names):
            vals = list(finals[(env, m)].values())
            mean, lo, hi = cis[(env, m)]  # the table's, not a second bootstrap
            err = None if not math.isfinite(lo) else [[mean - lo], [hi - mean]]
            ax.barh(i, mean, color=colours[m], xerr=err, capsize=2, height=0.7)
            ax.scatter(vals, [i] * len(vals), s=6, color="k", zorder=3)
        ax.set_yticks(range(len(names)), ticks, fontsize=7)
        ax.invert_yaxis()  # the methods file's order, top down
        ax.tick_params(axis="x", labelsize=7)
        ax.set_title(f"{env} ({usual})" if usual else env, fontsize=9)
    fig.suptitle("final return (mean, 95% CI; dots: seeds)", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "final_returns.png")


def _colours(order: list[str], drawn: list[str]) -> dict[str, Any]:
    """One colour per method, distinct for up to 60: the drawn (grid) methods take matplotlib's
    default cycle (tab20 past 10 of them), the others (probes, published-only rows) tab20b and
    tab20c, so a probe's bar never shares a colour with a curve's method."""
    import matplotlib

    rest = [m for m in order if m not in drawn]  # drawn: a sublist of order
    if len(drawn) <= 10:
        main = [f"C{i}" for i in range(10)]
    else:
        main = [matplotlib.colormaps["tab20"](i) for i in range(20)]
    extra = [matplotlib.colormaps[c](i) for c in ("tab20b", "tab20c") for i in range(20)]
    out: dict[str, Any] = {m: main[i % len(main)] for i, m in enumerate(drawn)}
    out.update({m: extra[i % len(extra)] for i, m in enumerate(rest)})
    return out


def _interp(r: RunResult, grid: np.ndarray) -> np.ndarray:
    ok = np.isfinite(r.returns)
    if ok.sum() < 2:
        return np.full(len(grid), np.nan)
    x, y = r.frames[ok], r.returns[ok]
    out = np.interp(grid, x, y)
    out[(grid > x.max()) | (grid < x.min())] = np.nan
    return out


def _band(curves: np.ndarray, resamples: int = 2000) -> tuple[np.ndarray, np.ndarray]:
    """Per point, the 95% bootstrap interval of the mean over seeds (NaN-aware)."""
    rng = np.random.default_rng(0)
    lo = np.full(curves.shape[1], np.nan)
    hi = np.full(curves.shape[1], np.nan)
    for j in range(curves.shape[1]):
        v = curves[:, j][np.isfinite(curves[:, j])]
        if len(v) < 2:
            continue
        means = v[rng.integers(0, len(v), (resamples, len(v)))].mean(axis=1)
        lo[j], hi[j] = np.quantile(means, [0.025, 0.975])
    return lo, hi
