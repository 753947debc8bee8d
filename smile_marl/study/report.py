"""The study's report, regenerated from the run JSONs alone: ``python -m smile_marl.study report``.

Writes into ``out`` (``docs/study``), and nowhere else: ``results.csv`` (derived), ``README.md``
(status, every hypothesis's verdict with its numbers, the tables, the plots; its ``## Reading``
section is hand-written and kept), ``SUMMARY.md`` (the verdicts in one table, what a front page
quotes), ``iqm.png`` (final return per robot: IQM with its interval and every
seed), ``improvement.png`` (the probability of improvement of each registered pair),
``profiles.png`` (performance profiles on normalised scores, with bootstrap bands) and
``curves.png`` (evaluation return against frames: IQM over seeds with bootstrap bands).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from smile_marl.study.analysis import (
    ENVS,
    H4_ENVS,
    JOINTS,
    MARGIN,
    METHODS,
    MIN_SEEDS,
    R_RANDOM,
    Study,
    bootstrap,
    iqm,
    load_runs,
)
from smile_marl.study.export import GRAPH_METHODS, derive_results

__all__ = ["write_report"]

PLANNED = {  # the registered design: (robot, method) -> seeds
    (e, m): (10 if e == "halfcheetah" else 5)
    for e in ENVS
    for m in METHODS
    if not (e == "swimmer" and m in ("full_central", "attention"))
    and not (e == "ant" and m in ("attention", "apodt_paper"))
}
STATEMENTS = {
    "H1": "`apodt` > `mappo` (the graph helps over per-joint PPO with the same critic)",
    "H2": f"`apodt` is not worse than `ppo` by more than {MARGIN:.2f} normalised",
    "H3": "`apodt` > `full_central` (the learned graph beats showing every joint everything)",
    "H4": "the learned graph is not uniform and depends on the posture (HalfCheetah)",
    "H5": "the advantage over `ppo` grows with the number of joints",
}
PAIRS = (("apodt", "mappo"), ("apodt", "full_central"), ("apodt", "ppo"), ("apodt_paper", "ppo"))
_READING = "## Reading"
_STATIC = "## Running it"


def _ci(v: tuple, fmt: str = ".2f") -> str:
    pt, lo, hi = v
    if pt is None or not math.isfinite(pt):
        return "–"
    if lo is None:
        return f"{pt:{fmt}} (points only)"
    return f"{pt:{fmt}} [{lo:{fmt}}, {hi:{fmt}}]"


def _num(v: float, fmt: str) -> str:
    return f"{v:{fmt}}" if v is not None and math.isfinite(v) else "–"


def _h4_value(g: dict[str, Any], sep: str) -> str:
    """H4's two numbers (of :meth:`Study.graph`) with their intervals."""
    return f"ρ {_ci(g['entropy'], '.3f')}{sep}excess MI {_ci(g['excess_mi'], '.3f')} bits"


def _hypotheses_table(study: Study, h: dict[str, dict[str, Any]]) -> list[str]:
    lines = [
        "| | hypothesis | statistic | value [95% CI] | verdict | per robot |",
        "|---|---|---|---|---|---|",
    ]
    for k in ("H1", "H2", "H3", "H5"):
        r = h[k]
        per = "; ".join(f"{e} {_ci(v)} ({vd})" for e, (v, vd) in r.get("per_env", {}).items())
        if k == "H5" and r.get("envs"):
            rho = "; ".join(
                f"Spearman ρ({m}) {_num(c, '.2f')} (p {_num(pv, '.2f')})"
                for m, (c, pv) in r["spearman"].items()
            )
            per = "slope(mappo − ppo) " + _ci(r["secondary"]["mappo"], ".3f") + "; " + rho
        value = _ci(r["value"], ".3f") if "value" in r else "–"
        stat = r.get("statistic", "–")
        lines.append(
            f"| {k} | {STATEMENTS[k]} | {stat} | {value} | **{r['verdict']}** | {per or '–'} |"
        )
    g = h["H4"]["per_env"]["halfcheetah"]
    value = _h4_value(g, "; ") if g.get("seeds") else "–"
    others = "; ".join(
        f"{e}: {d['verdict']} ({d.get('seeds', 0)} seeds)"
        for e, d in h["H4"]["per_env"].items()
        if e != "halfcheetah"
    )
    lines.insert(
        5,
        f"| H4 | {STATEMENTS['H4']} | relative row entropy ρ < 0.95 and excess MI > 0 | {value} | "
        f"**{h['H4']['verdict']}** | {others} |",
    )
    return lines


def _returns_table(study: Study) -> list[str]:
    methods = study.methods()
    lines = ["| robot (joints) | " + " | ".join(f"`{m}`" for m in methods) + " |"]
    lines.append("|---" * (len(methods) + 1) + "|")
    for e in ENVS:
        if not any((e, m) in study.raw for m in methods):
            continue
        cells = []
        for m in methods:
            if (e, m) not in study.raw:
                cells.append("")
                continue
            x = study.raw[(e, m)]
            pts = ", ".join(f"{v:.0f}" for v in x)
            cells.append(f"{_ci(study.cell_iqm(e, m), '.0f')} ({len(x)}: {pts})")
        lines.append(f"| {e} ({JOINTS[e]}) | " + " | ".join(cells) + " |")
    common = study.envs_with(*methods)
    for label, envs in (("all its robots", None), ("+".join(common), common)):
        if envs is not None and (not common or len(common) == len(ENVS)):
            continue
        cells = []
        for m in methods:
            ran = [e for e in (envs or ENVS) if (e, m) in study.norm]
            cells.append(f"{_ci(study.aggregate_iqm(m, ran), '.2f')} ({len(ran)} robots)")
        lines.append(f"| **normalised, {label}** | " + " | ".join(cells) + " |")
    return lines


def _welch_table(study: Study) -> list[str]:
    lines = [
        "| robot | pair | seeds | mean difference | p | p (Holm) |",
        "|---|---|---|---|---|---|",
    ]
    for r in study.welch_tests(PAIRS):
        lines.append(
            f"| {r['env']} | `{r['a']}` − `{r['b']}` | {r['seeds'][0]}, {r['seeds'][1]} | "
            f"{r['difference']:+.0f} | {_num(r['p'], '.3f')} | {_num(r['p_holm'], '.3f')} |"
        )
    return lines


def _graph_table(study: Study) -> list[str]:
    """H4's diagnostics of every graph method on every robot it ran (H4's primary cell is
    HalfCheetah's ``apodt``; the others are reported alike, by the same rule)."""
    lines = [
        "| robot | method | seeds (not analysable) | relative row entropy ρ | excess MI (bits) | "
        "permutation p (median) | verdict |",
        "|---|---|---|---|---|---|---|",
    ]
    for e in H4_ENVS:
        for m in GRAPH_METHODS:
            if (e, m) not in study.raw:
                continue
            g = study.graph(e, m)
            if not g["seeds"]:
                lines.append(f"| {e} | `{m}` | 0 ({g['not_analysable']}) | – | – | – | "
                             f"{g['verdict']} |")  # fmt: skip
                continue
            lines.append(
                f"| {e} | `{m}` | {g['seeds']} ({g['not_analysable']}) | "
                f"{_ci(g['entropy'], '.3f')} | {_ci(g['excess_mi'], '.3f')} | "
                f"{np.median(g['p_values']):.3f} | {g['verdict']} |"
            )
    return lines


def _cost_table(study: Study) -> list[str]:
    lines = [
        "| robot | " + " | ".join(f"`{m}`" for m in METHODS) + " |",
        "|---" * (len(METHODS) + 1) + "|",
    ]
    for e in ENVS:
        row = []
        for m in METHODS:
            v = [r.update_s for r in study.runs if (r.env, r.method) == (e, m) and r.update_s]
            row.append(f"{np.median(v) * 1000:.0f}" if v else "")
        if any(row):
            lines.append(f"| {e} | " + " | ".join(row) + " |")
    return lines


def _plots(study: Study, out: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = dict(zip(METHODS, plt.rcParams["axes.prop_cycle"].by_key()["color"]))
    envs = [e for e in ENVS if any((e, m) in study.raw for m in METHODS)]
    files = []
    # IQM per robot with intervals and every seed
    fig, axes = plt.subplots(1, len(envs), figsize=(3.2 * len(envs), 3.2), squeeze=False)
    for ax, e in zip(axes[0], envs):
        ms = [m for m in METHODS if (e, m) in study.raw]
        for i, m in enumerate(ms):
            pt, lo, hi = study.cell_iqm(e, m)
            ax.bar(i, pt, color=colours[m], alpha=0.6)
            if lo is not None:
                ax.errorbar(i, pt, yerr=[[pt - lo], [hi - pt]], color="k", capsize=3)
            x = study.raw[(e, m)]
            ax.scatter(np.full(len(x), i) + np.linspace(-0.2, 0.2, len(x)), x, s=8, color="k")
        ax.set_xticks(range(len(ms)), ms, rotation=60, fontsize=7)
        ax.set_title(f"{e} ({JOINTS[e]} joints)", fontsize=9)
    axes[0][0].set_ylabel("final evaluation return (IQM, 95% CI)")
    fig.tight_layout()
    fig.savefig(out / "iqm.png", dpi=110)
    plt.close(fig)
    files.append("iqm.png")
    # probability of improvement per pair
    fig, ax = plt.subplots(figsize=(6.5, 3.2))
    labels, k = [], 0
    for a, b in PAIRS:
        penvs = study.envs_with(a, b)
        if not penvs:
            continue
        for e in [*penvs, "all"]:
            pt, lo, hi = study.improvement(a, b, penvs if e == "all" else [e])
            ax.errorbar(pt, k, xerr=None if lo is None else [[pt - lo], [hi - pt]], fmt="o",
                        color="k" if e == "all" else colours[a], capsize=3)  # fmt: skip
            labels.append(f"P({a} > {b}) {e}")
            k += 1
    if labels:
        ax.axvline(0.5, color="grey", ls="--")
        ax.set_yticks(range(len(labels)), labels, fontsize=6)
        ax.set_xlim(0, 1)
        ax.set_xlabel("probability of improvement (95% stratified bootstrap CI)")
        fig.tight_layout()
        fig.savefig(out / "improvement.png", dpi=110)
        files.append("improvement.png")
    plt.close(fig)
    # performance profiles with bands
    taus = np.linspace(-0.5, 2.5, 61)
    fig, ax = plt.subplots(figsize=(5, 3.2))
    for m in METHODS:
        menvs = study.envs_with(m)
        if not menvs:
            continue
        cells = {e: study.norm[(e, m)] for e in menvs}
        ax.plot(taus, study.profile(m, taus), color=colours[m], label=m)
        if all(len(v) >= MIN_SEEDS for v in cells.values()):
            rng = np.random.default_rng(0)
            draws = np.stack([
                np.mean([(v[rng.integers(0, len(v), len(v))][:, None] > taus).mean(0)
                         for v in cells.values()], axis=0)
                for _ in range(2000)
            ])  # fmt: skip
            lo, hi = np.percentile(draws, [2.5, 97.5], axis=0)
            ax.fill_between(taus, lo, hi, color=colours[m], alpha=0.15)
    ax.set_xlabel("normalised score τ (0: random, 1: PPO's median)")
    ax.set_ylabel("fraction of runs > τ")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "profiles.png", dpi=110)
    plt.close(fig)
    files.append("profiles.png")
    # evaluation curves
    fig, axes = plt.subplots(1, len(envs), figsize=(3.2 * len(envs), 3.0), squeeze=False)
    for ax, e in zip(axes[0], envs):
        for m in METHODS:
            rs = [r for r in study.runs if (r.env, r.method) == (e, m)]
            if not rs:
                continue
            frames = sorted({f for r in rs for f, _ in r.evals})
            mat = np.array([[dict(r.evals).get(f, np.nan) for f in frames] for r in rs])
            ok = ~np.isnan(mat).any(0)
            frames, mat = np.array(frames)[ok], mat[:, ok]
            ax.plot(frames, iqm(mat.T), color=colours[m], label=m)
            if len(rs) >= MIN_SEEDS:
                band = [
                    bootstrap({0: mat[:, j]}, lambda c: iqm(c[0]), reps=2000)
                    for j in range(mat.shape[1])
                ]
                ax.fill_between(
                    frames, [b[1] for b in band], [b[2] for b in band], color=colours[m], alpha=0.15
                )
        ax.set_title(e, fontsize=9)
        ax.set_xlabel("frames", fontsize=8)
    axes[0][0].set_ylabel("evaluation return (IQM)")
    axes[0][0].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(out / "curves.png", dpi=110)
    plt.close(fig)
    files.append("curves.png")
    return files


def _reproduction(out: Path) -> list[str]:
    """The reruns of the first registration's exports (Amendment 1), compared bit for bit."""
    first = out / "first_registration" / "runs"
    if not first.is_dir() or not (out / "runs").is_dir():
        return []
    from smile_marl.study.reproduce import compare_exports

    try:
        rows = compare_exports(first, out / "runs")
    except ValueError:  # none rerun yet
        return []
    total = len(list(first.glob("*.json")))
    same = [name for name, ok, _ in rows if ok]
    lines = [
        "",
        "## Reproduction across commits",
        "",
        f"Of the {total} runs exported under the first registration (commit `4c6bf61`, "
        "[first_registration/](first_registration/README.md), not counted), "
        f"{len(rows)} have been rerun on the registered commit: **{len(same)} of {len(rows)} "
        "identical** (every evaluation's per-episode returns, bit for bit; "
        "`python -m smile_marl.study compare docs/study/first_registration/runs docs/study/runs`).",
    ]
    lines += [f"* `{name}`: {detail}" for name, ok, detail in rows if not ok]
    return lines


def _summary(study: Study | None, h: dict[str, dict[str, Any]], runs: int, planned: int) -> list:
    """``SUMMARY.md``: every verdict with its number, and the like-for-like aggregate (what a
    front page quotes; the report never edits a file outside ``out``)."""
    state = "complete" if runs >= planned else "provisional: the study is incomplete"
    lines = ["# The study in one table", "",
             f"**{runs} of {planned} runs in** ({state}; the report: [README.md](README.md)).",
             ""]  # fmt: skip
    if study is None:
        return lines
    lines += ["| | hypothesis | value [95% CI] | verdict |", "|---|---|---|---|"]
    for k in ("H1", "H2", "H3", "H4", "H5"):
        r = h[k]
        if k == "H4":
            g = r["per_env"]["halfcheetah"]
            value = _h4_value(g, ", ") if g.get("seeds") else "–"
        else:
            value = f"{r.get('statistic', '')} = {_ci(r['value'], '.3f')}" if "value" in r else "–"
        lines.append(f"| {k} | {STATEMENTS[k]} | {value} | **{r['verdict']}** |")
    methods = study.methods()
    common = study.envs_with(*methods)
    if common:
        agg = ", ".join(
            f"`{m}` {_ci(study.aggregate_iqm(m, common), '.2f')}" for m in methods
        )  # fmt: skip
        lines += ["", f"Normalised IQM over {', '.join(common)} (0: random, 1: `ppo`'s median): "
                  f"{agg}."]  # fmt: skip
    return lines


def write_report(out: str | Path = "docs/study") -> str:
    """Regenerate the report in ``out`` from ``out/runs/*.json`` (``README.md``, ``SUMMARY.md``,
    ``results.csv``, the plots); returns the README's text. Nothing outside ``out`` is
    written."""
    out = Path(out)
    derive_results(out)
    runs = load_runs(out)
    readme_path = out / "README.md"
    old = readme_path.read_text() if readme_path.exists() else ""
    reading = old[old.index(_READING) :].split(_STATIC)[0].rstrip() + "\n" if _READING in old else (
        f"{_READING}\n\n(written by hand once the results are in; kept on regeneration)\n"
    )  # fmt: skip
    static = old[old.index(_STATIC) :] if _STATIC in old else ""
    planned = sum(PLANNED.values())
    have: dict[tuple[str, str], int] = {}
    for r in runs:
        have[(r.env, r.method)] = have.get((r.env, r.method), 0) + 1
    lines = [
        "# The fresh-seed study of SMILE against its controls",
        "",
        f"**{len(runs)} of {planned} runs in.** Registered in "
        "[PREREGISTRATION.md](PREREGISTRATION.md) at the commit named in "
        "[REGISTRATION.md](REGISTRATION.md). Regenerate with `python -m smile_marl.study report` "
        "(from `runs/*.json` alone).",
    ]
    if len(runs) < planned:
        lines += ["", "*Provisional: the study is incomplete; every verdict below can change.*"]
    study: Study | None = None
    h: dict[str, dict[str, Any]] = {}
    if runs:
        study = Study(runs)
        h = study.hypotheses()
        refs = ", ".join(
            f"{e} {R_RANDOM[e]:.1f} → {study.reference(e):.0f}"
            for e in ENVS
            if (e, "ppo") in study.raw
        )
        lines += [
            "",
            "## Hypotheses",
            "",
            "Intervals: 95% stratified bootstrap (10,000 resamples); verdicts by the registered "
            "rules (supported: the interval lies on the hypothesis's side; not supported: on the "
            "other; inconclusive: it holds the threshold).",
            "",
            *_hypotheses_table(study, h),
            "",
            "## Final evaluation returns",
            "",
            "IQM [95% CI] (seeds: every seed's final return); intervals only for cells of at "
            f"least {MIN_SEEDS} seeds. Normalised scores use R_random → R_ppo per robot: {refs}. "
            "The last rows pool the normalised scores over robots (stratified bootstrap, "
            "strata: robots; each run weighs the same, so HalfCheetah's 10 seeds weigh twice "
            "another robot's 5): over every robot the method ran, and over the robots where "
            "every method ran, the only like-for-like aggregate.",
            "",
            *_returns_table(study),
            "",
            "## Secondary: Welch's t-test",
            "",
            "Two-sided Welch's t-test of the raw final returns per robot and pair, the p-values "
            "also Holm-corrected over the pairs tested on that robot (registered as secondary: "
            "the verdicts above do not use it).",
            "",
            *_welch_table(study),
            "",
            "## The learned graphs (H4's diagnostics)",
            "",
            "Per run, on its final policy's 20 held-out evaluation episodes: ρ, the mean over "
            "steps and joints of a DoI row's entropy over log n (1: uniform); the excess MI, "
            "I(posture; the joint each joint attends to most) minus its mean under 200 circular "
            "shifts of the posture sequence, and the fraction of shifts at least as large (the "
            "permutation p). Means over the analysable seeds with 95% bootstrap intervals; the "
            "verdict by H4's rule (ρ < 0.95 and excess MI > 0). H4's test is HalfCheetah's "
            "`apodt`; the others are reported alike.",
            "",
            *_graph_table(study),
            "",
            "## Plots",
            "",
            *[f"![{f}]({f})" for f in _plots(study, out)],
            "",
            "## Cost per update",
            "",
            "Median milliseconds of an iteration's update (10 epochs of 8 minibatches of 512 "
            "frames), two runs side by side on one 2-core machine:",
            "",
            *_cost_table(study),
        ]
    lines += ["", "## Runs", ""]
    lines += [
        "| robot | " + " | ".join(f"`{m}`" for m in METHODS) + " |",
        "|---" * (len(METHODS) + 1) + "|",
    ]
    for e in ENVS:
        row = [
            f"{have.get((e, m), 0)}/{PLANNED[(e, m)]}" if (e, m) in PLANNED else "" for m in METHODS
        ]
        lines.append(f"| {e} | " + " | ".join(row) + " |")
    lines += _reproduction(out)
    text = "\n".join(lines) + "\n\n" + reading + ("\n" + static if static else "")
    summary = "\n".join(_summary(study, h, len(runs), planned)) + "\n"
    if not (out / "SUMMARY.md").exists() or (out / "SUMMARY.md").read_text() != summary:
        (out / "SUMMARY.md").write_text(summary)
    readme_path.write_text(text)
    return text
