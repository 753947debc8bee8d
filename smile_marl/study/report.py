"""A study's report, regenerated from its run JSONs alone: ``python -m smile_marl.study report``.

Reads the study's design and hypotheses from ``out/study.yml`` (:mod:`smile_marl.study.spec`)
and writes into ``out`` (``docs/study``: the first study), and nowhere else: ``results.csv``
(derived), ``README.md`` (status, every hypothesis's verdict with its numbers, the tables, the
plots; its ``## Reading`` section is hand-written and kept), ``SUMMARY.md`` (the verdicts in one
table, what a front page quotes), ``iqm.png`` (final return per robot: IQM with its interval and
every seed), ``improvement.png`` (the probability of improvement of each of the study's
``pairs``), ``profiles.png`` (performance profiles on normalised scores, with bootstrap bands)
and ``curves.png`` (evaluation return against frames: IQM over seeds with bootstrap bands).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from smile_marl.study.analysis import Study, bootstrap, iqm, load_runs
from smile_marl.study.export import derive_results
from smile_marl.study.spec import Hypothesis, StudySpec, load_study

__all__ = ["write_report"]

_READING = "## Reading"
_POOLING = {
    "runs": "each run weighs the same",
    "robots": "the mean of the robots' IQMs: every robot weighs the same",
}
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


def _graph_value(g: dict[str, Any], sep: str) -> str:
    """A ``graph`` test's two numbers (of :meth:`Study.graph`) with their intervals."""
    return f"ρ {_ci(g['entropy'], '.3f')}{sep}excess MI {_ci(g['excess_mi'], '.3f')} bits"


def _primary(r: dict[str, Any]) -> dict[str, Any]:
    """A ``graph`` test's primary robot's diagnostics (of :meth:`Study.test`)."""
    return r["per_env"][r["envs"][0]]


def _hypotheses_table(study: Study, h: dict[str, dict[str, Any]]) -> list[str]:
    lines = [
        "| | hypothesis | statistic | value [95% CI] | verdict | per robot |",
        "|---|---|---|---|---|---|",
    ]
    for k, hyp in study.spec.hypotheses.items():
        r = h[k]
        if hyp.test == "graph":
            g = _primary(r)
            value = _graph_value(g, "; ") if g.get("seeds") else "–"
            others = "; ".join(
                f"{e}: {d['verdict']} ({d.get('seeds', 0)} seeds)"
                for e, d in r["per_env"].items()
                if e != r["envs"][0]
            )
            lines.append(
                f"| {k} | {hyp.statement} | {hyp.statistic} | {value} | **{r['verdict']}** | "
                f"{others} |"
            )
            continue
        per = "; ".join(f"{e} {_ci(v)} ({vd})" for e, (v, vd) in r.get("per_env", {}).items())
        if hyp.test == "slope" and r.get("envs"):
            rho = "; ".join(
                f"Spearman ρ({m}) {_num(c, '.2f')} (p {_num(pv, '.2f')})"
                for m, (c, pv) in r["spearman"].items()
            )
            per = (
                "".join(
                    f"slope({m} − {hyp.b}) " + _ci(v, ".3f") + "; "
                    for m, v in r["secondary"].items()
                )
                + rho
            )
        value = _ci(r["value"], ".3f") if "value" in r else "–"
        stat = r.get("statistic", "–")
        lines.append(
            f"| {k} | {hyp.statement} | {stat} | {value} | **{r['verdict']}** | {per or '–'} |"
        )
    return lines


def _correction_table(study: Study, h: dict[str, dict[str, Any]]) -> list[str]:
    """The confirmatory family's permutation p-values, Holm-adjusted, and what they make of
    each interval's verdict (the study's ``correction: holm``)."""
    lines = [
        "| | statistic | interval's verdict | p (permutation, one-sided) | p (Holm) | verdict |",
        "|---|---|---|---|---|---|",
    ]
    for k in study.spec.confirmatory:
        r = h[k]
        lines.append(
            f"| {k} | {r.get('statistic', '–')} | {r['interval_verdict']} | "
            f"{_num(r['p'], '.4f')} | {_num(r['p_holm'], '.4f')} | **{r['verdict']}** |"
        )
    return lines


def _leave_one_out_table(study: Study, h: dict[str, dict[str, Any]]) -> list[str]:
    """Each pairwise hypothesis with each of its robots left out in turn."""
    lines = ["| | robot left out: value [95% CI] (verdict) |", "|---|---|"]
    for k, r in h.items():
        if "leave_one_out" not in r:
            continue
        cells = "; ".join(
            f"{e}: {_ci(v, '.3f')} ({vd})" for e, (v, vd) in r["leave_one_out"].items()
        )
        lines.append(f"| {k} | {cells or '– (too few robots)'} |")
    return lines


def _returns_table(study: Study) -> list[str]:
    methods = study.methods()
    lines = ["| robot (joints) | " + " | ".join(f"`{m}`" for m in methods) + " |"]
    lines.append("|---" * (len(methods) + 1) + "|")
    for e in study.envs:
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
        lines.append(f"| {e} ({study.spec.robots[e].joints}) | " + " | ".join(cells) + " |")
    common = study.envs_with(*methods)
    for label, envs in (("all its robots", None), ("+".join(common), common)):
        if envs is not None and (not common or len(common) == len(study.envs)):
            continue
        cells = []
        for m in methods:
            ran = [e for e in (envs or study.envs) if (e, m) in study.norm]
            cells.append(f"{_ci(study.aggregate_iqm(m, ran), '.2f')} ({len(ran)} robots)")
        lines.append(f"| **normalised, {label}** | " + " | ".join(cells) + " |")
    return lines


def _welch_table(study: Study) -> list[str]:
    lines = [
        "| robot | pair | seeds | mean difference | p | p (Holm) |",
        "|---|---|---|---|---|---|",
    ]
    for r in study.welch_tests():
        lines.append(
            f"| {r['env']} | `{r['a']}` − `{r['b']}` | {r['seeds'][0]}, {r['seeds'][1]} | "
            f"{r['difference']:+.0f} | {_num(r['p'], '.3f')} | {_num(r['p_holm'], '.3f')} |"
        )
    return lines


def _graph_table(study: Study, hyp: Hypothesis) -> list[str]:
    """A ``graph`` hypothesis's diagnostics, of every graph method on each of its robots where
    the method ran (its primary cell is its first robot's ``method``; the others are reported
    alike, by the same rule)."""
    lines = [
        "| robot | method | seeds (not analysable) | relative row entropy ρ | excess MI (bits) | "
        "permutation p (median) | verdict |",
        "|---|---|---|---|---|---|---|",
    ]
    for e in hyp.robots or ():
        for m in study.spec.graph_methods:
            if (e, m) not in study.raw:
                continue
            g = study.graph(e, m, entropy_bound=hyp.entropy_bound, mi_floor=hyp.mi_floor)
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
    methods = study.spec.methods
    lines = [
        "| robot | " + " | ".join(f"`{m}`" for m in methods) + " |",
        "|---" * (len(methods) + 1) + "|",
    ]
    for e in study.envs:
        row = []
        for m in methods:
            v = [r.update_s for r in study.runs if (r.env, r.method) == (e, m) and r.update_s]
            row.append(f"{np.median(v) * 1000:.0f}" if v else "")
        if any(row):
            lines.append(f"| {e} | " + " | ".join(row) + " |")
    return lines


def _plots(study: Study, out: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    spec = study.spec
    methods = spec.methods
    colours = dict(zip(methods, plt.rcParams["axes.prop_cycle"].by_key()["color"]))
    envs = [e for e in study.envs if any((e, m) in study.raw for m in methods)]
    files = []
    # IQM per robot with intervals and every seed
    fig, axes = plt.subplots(1, len(envs), figsize=(3.2 * len(envs), 3.2), squeeze=False)
    for ax, e in zip(axes[0], envs):
        ms = [m for m in methods if (e, m) in study.raw]
        for i, m in enumerate(ms):
            pt, lo, hi = study.cell_iqm(e, m)
            ax.bar(i, pt, color=colours[m], alpha=0.6)
            if lo is not None:
                ax.errorbar(i, pt, yerr=[[pt - lo], [hi - pt]], color="k", capsize=3)
            x = study.raw[(e, m)]
            ax.scatter(np.full(len(x), i) + np.linspace(-0.2, 0.2, len(x)), x, s=8, color="k")
        ax.set_xticks(range(len(ms)), ms, rotation=60, fontsize=7)
        ax.set_title(f"{e} ({spec.robots[e].joints} joints)", fontsize=9)
    axes[0][0].set_ylabel("final evaluation return (IQM, 95% CI)")
    fig.tight_layout()
    fig.savefig(out / "iqm.png", dpi=110)
    plt.close(fig)
    files.append("iqm.png")
    # probability of improvement per pair
    fig, ax = plt.subplots(figsize=(6.5, 3.2))
    labels, k = [], 0
    for a, b in spec.pairs:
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
    for m in methods:
        menvs = study.envs_with(m)
        if not menvs:
            continue
        cells = {e: study.norm[(e, m)] for e in menvs}
        ax.plot(taus, study.profile(m, taus), color=colours[m], label=m)
        if all(len(v) >= spec.min_seeds for v in cells.values()):
            rng = np.random.default_rng(0)
            draws = np.stack([
                np.mean([(v[rng.integers(0, len(v), len(v))][:, None] > taus).mean(0)
                         for v in cells.values()], axis=0)
                for _ in range(2000)
            ])  # fmt: skip
            lo, hi = np.percentile(draws, [2.5, 97.5], axis=0)
            ax.fill_between(taus, lo, hi, color=colours[m], alpha=0.15)
    ax.set_xlabel(f"normalised score τ (0: random, 1: {spec.reference.upper()}'s median)")
    ax.set_ylabel("fraction of runs > τ")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "profiles.png", dpi=110)
    plt.close(fig)
    files.append("profiles.png")
    # evaluation curves
    fig, axes = plt.subplots(1, len(envs), figsize=(3.2 * len(envs), 3.0), squeeze=False)
    for ax, e in zip(axes[0], envs):
        for m in methods:
            rs = [r for r in study.runs if (r.env, r.method) == (e, m)]
            if not rs:
                continue
            frames = sorted({f for r in rs for f, _ in r.evals})
            mat = np.array([[dict(r.evals).get(f, np.nan) for f in frames] for r in rs])
            ok = ~np.isnan(mat).any(0)
            frames, mat = np.array(frames)[ok], mat[:, ok]
            ax.plot(frames, iqm(mat.T), color=colours[m], label=m)
            if len(rs) >= spec.min_seeds:
                band = [
                    bootstrap(
                        {0: mat[:, j]}, lambda c: iqm(c[0]), reps=2000, min_seeds=spec.min_seeds
                    )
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


def _reproduction(out: Path, spec: StudySpec) -> list[str]:
    """The reruns of an earlier registration's exports (the study's ``reproduction``), compared
    bit for bit."""
    if spec.reproduction is None:
        return []
    first = out / spec.reproduction["runs"]
    if not first.is_dir() or not (out / "runs").is_dir():
        return []
    from smile_marl.study.reproduce import compare_exports

    try:
        rows = compare_exports(first, out / "runs")
    except ValueError:  # none rerun yet
        return []
    total = len(list(first.glob("*.json")))
    same = [name for name, ok, _ in rows if ok]
    folder = spec.reproduction["runs"].rstrip("/").rsplit("/", 1)[0]
    lines = [
        "",
        "## Reproduction across commits",
        "",
        f"Of the {total} runs exported under the first registration (commit "
        f"`{spec.reproduction['commit']}`, [{folder}/]({folder}/README.md), not counted), "
        f"{len(rows)} have been rerun on the registered commit: **{len(same)} of {len(rows)} "
        "identical** (every evaluation's per-episode returns, bit for bit; "
        f"`python -m smile_marl.study compare {spec.folder}/{spec.reproduction['runs']} "
        f"{spec.folder}/runs`).",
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
    for k, hyp in study.spec.hypotheses.items():
        r = h[k]
        if hyp.test == "graph":
            g = _primary(r)
            value = _graph_value(g, ", ") if g.get("seeds") else "–"
        else:
            value = f"{r.get('statistic', '')} = {_ci(r['value'], '.3f')}" if "value" in r else "–"
        lines.append(f"| {k} | {hyp.statement} | {value} | **{r['verdict']}** |")
    methods = study.methods()
    common = study.envs_with(*methods)
    if common:
        agg = ", ".join(
            f"`{m}` {_ci(study.aggregate_iqm(m, common), '.2f')}" for m in methods
        )  # fmt: skip
        lines += ["", f"Normalised IQM over {', '.join(common)} (0: random, 1: "
                  f"`{study.spec.reference}`'s median): {agg}."]  # fmt: skip
    return lines


def write_report(out: str | Path = "docs/study") -> str:
    """Regenerate the report of the study in ``out`` (its ``study.yml``) from ``out/runs/*.json``
    (``README.md``, ``SUMMARY.md``, ``results.csv``, the plots); returns the README's text.
    Nothing outside ``out`` is written."""
    out = Path(out)
    spec = load_study(out)  # first: a bad study file writes nothing
    runs = load_runs(out)
    study: Study | None = Study(runs, spec) if runs else None  # checks the runs' names
    derive_results(out)
    readme_path = out / "README.md"
    old = readme_path.read_text() if readme_path.exists() else ""
    reading = old[old.index(_READING) :].split(_STATIC)[0].rstrip() + "\n" if _READING in old else (
        f"{_READING}\n\n(written by hand once the results are in; kept on regeneration)\n"
    )  # fmt: skip
    static = old[old.index(_STATIC) :] if _STATIC in old else ""
    plan = spec.planned
    planned = sum(plan.values())
    methods = spec.methods
    have: dict[tuple[str, str], int] = {}
    for r in runs:
        have[(r.env, r.method)] = have.get((r.env, r.method), 0) + 1
    command = "python -m smile_marl.study report" + (
        "" if spec.folder == "docs/study" else f" --out {spec.folder}"
    )
    lines = [
        f"# {spec.title}",
        "",
        f"**{len(runs)} of {planned} runs in.** Registered in "
        "[PREREGISTRATION.md](PREREGISTRATION.md) at the commit named in "
        f"[REGISTRATION.md](REGISTRATION.md). Regenerate with `{command}` "
        "(from `runs/*.json` alone).",
    ]
    if len(runs) < planned:
        lines += ["", "*Provisional: the study is incomplete; every verdict below can change.*"]
    h: dict[str, dict[str, Any]] = {}
    if study is not None:
        h = study.hypotheses()
        ref = spec.reference
        refs = ", ".join(
            f"{e} {spec.robots[e].random_return:.1f} → {study.reference(e):.0f}"
            for e in study.envs
            if (e, ref) in study.raw
        )
        graphs = [hyp for hyp in spec.hypotheses.values() if hyp.test == "graph"]
        lines += [
            "",
            "## Hypotheses",
            "",
            f"Intervals: 95% stratified bootstrap ({spec.resamples:,} resamples); verdicts by the "
            "registered rules (supported: the interval lies on the hypothesis's side; not "
            "supported: on the other; inconclusive: it holds the threshold).",
            "",
            *_hypotheses_table(study, h),
        ]
        if spec.correction == "holm":
            lines += [
                "",
                "## Multiplicity: Holm across the confirmatory hypotheses",
                "",
                f"Each confirmatory hypothesis's one-sided permutation test ({spec.permutations:,} "
                "relabellings of the two methods' runs within each robot; the null: no "
                "difference, or for a non-inferiority test a difference of −margin), the "
                f"p-values Holm-adjusted across the {len(spec.confirmatory)} of them. A hypothesis "
                f"is supported only when its interval says so and its adjusted p is below "
                f"{spec.alpha:g}; the verdict column of the table above is this one.",
                "",
                *_correction_table(study, h),
            ]
        if spec.leave_one_robot_out:
            lines += [
                "",
                "## Sensitivity: one robot left out",
                "",
                "Each pairwise hypothesis's statistic and interval with each of its robots left "
                "out in turn, by the same rule (reported; no verdict uses it).",
                "",
                *_leave_one_out_table(study, h),
            ]
        lines += [
            "",
            "## Final evaluation returns",
            "",
            "IQM [95% CI] (seeds: every seed's final return); intervals only for cells of at "
            f"least {spec.min_seeds} seeds. Normalised scores use R_random → R_{ref} per robot: "
            f"{refs}. The last rows pool the normalised scores over robots (stratified "
            f"bootstrap, strata: robots; {spec.notes.get('pooling', _POOLING[spec.weighting])}"
            "): over every robot the method ran, and over the robots where every method ran, "
            "the only like-for-like aggregate.",
            "",
            *_returns_table(study),
        ]
        if spec.pairs:
            lines += [
                "",
                "## Secondary: Welch's t-test",
                "",
                "Two-sided Welch's t-test of the raw final returns per robot and pair, the "
                "p-values also Holm-corrected over the pairs tested on that robot (registered "
                "as secondary: the verdicts above do not use it).",
                "",
                *_welch_table(study),
            ]
        for hyp in graphs:
            lines += [
                "",
                f"## The learned graphs ({hyp.name}'s diagnostics)",
                "",
                spec.notes.get(
                    "graphs",
                    f"Relative row entropy ρ and excess MI per run; the verdict by {hyp.name}'s "
                    f"rule (ρ < {hyp.entropy_bound:g} and excess MI > 0).",
                ),
                "",
                *_graph_table(study, hyp),
            ]
        lines += [
            "",
            "## Plots",
            "",
            *[f"![{f}]({f})" for f in _plots(study, out)],
            "",
            "## Cost per update",
            "",
            spec.notes.get("cost", "Median milliseconds of an iteration's update:"),
            "",
            *_cost_table(study),
        ]
    lines += ["", "## Runs", ""]
    lines += [
        "| robot | " + " | ".join(f"`{m}`" for m in methods) + " |",
        "|---" * (len(methods) + 1) + "|",
    ]
    for e in spec.robots:
        row = [f"{have.get((e, m), 0)}/{plan[(e, m)]}" if (e, m) in plan else "" for m in methods]
        lines.append(f"| {e} | " + " | ".join(row) + " |")
    lines += _reproduction(out, spec)
    text = "\n".join(lines) + "\n\n" + reading + ("\n" + static if static else "")
    summary = "\n".join(_summary(study, h, len(runs), planned)) + "\n"
    if not (out / "SUMMARY.md").exists() or (out / "SUMMARY.md").read_text() != summary:
        (out / "SUMMARY.md").write_text(summary)
    readme_path.write_text(text)
    return text
