"""``python -m smile_marl.study check``: a study's file read and checked before its runs start.

    python -m smile_marl.study check --out studies/mine [--grid grid.yml --methods methods.yml]

Prints the design (robots, cells, runs) and every hypothesis with its test and decision rule, as
the report will apply them. With ``--grid`` (and the methods file ``smile-grid`` reads, default
``configs/grid/methods.yml``) the grid's runs must be exactly the study's design: the same
``<robot>__<method>__<seed>`` runs at the study's frames, so that what runs is what is analysed.
"""

from __future__ import annotations

from pathlib import Path

from smile_marl.study.spec import Hypothesis, StudySpec, load_study

__all__ = ["check_study", "describe", "grid_differences"]


def _rule(h: Hypothesis) -> str:
    if h.test == "graph":
        return (f"{h.method}'s {h.statistic} on {h.primary} (not supported: ρ above it, or MI "
                f"below {h.mi_floor:g})")  # fmt: skip
    return f"{h.statistic}, supported if its interval lies above {h.bound:g}"


def describe(spec: StudySpec) -> list[str]:
    """The design and the hypotheses, a line each."""
    plan = spec.planned
    lines = [
        f"{spec.title}: {len(spec.robots)} robot(s), {len(spec.methods)} method(s), "
        f"{len(plan)} cell(s), {sum(plan.values())} run(s) of {spec.frames} frames"
    ]
    for r in spec.robots.values():
        seeds = spec.seeds_of(r.name)
        ran = [m for m in spec.methods if (r.name, m) in plan]
        lines.append(f"  {r.name} ({r.env}, {r.joints} joints, random {r.random_return:g}): "
                     f"seeds {seeds.start}–{seeds.stop - 1}, {', '.join(ran)}")  # fmt: skip
    lines.append(
        f"  normalised: 0 = random, 1 = the median of {spec.reference}'s runs; "
        f"{spec.resamples} resamples, points only under {spec.min_seeds} seeds"
    )
    for name, h in spec.hypotheses.items():
        lines.append(f"  {name} ({h.test}): {h.statement}: {_rule(h)}")
    return lines


def grid_differences(spec: StudySpec, grid_path: str | Path, methods_path: str | Path | None
                     ) -> list[str]:  # fmt: skip
    """How the grid's runs differ from the study's design (empty: none)."""
    from smile_marl.experiments.grid import DEFAULT_METHODS, load_grid, load_methods, plan

    grid = load_grid(grid_path)
    runs = plan(grid, load_methods(methods_path or DEFAULT_METHODS))
    ran = {(r.env, r.method, r.seed) for r in runs}
    design = {(e, m, s) for (e, m) in spec.planned for s in spec.seeds_of(e)}
    out = [f"the grid runs {e}__{m}__{s}, which the study does not plan"
           for e, m, s in sorted(ran - design)]  # fmt: skip
    out += [f"the study plans {e}__{m}__{s}, which the grid does not run"
            for e, m, s in sorted(design - ran)]  # fmt: skip
    short = sorted({r.frames for r in runs if r.frames != spec.frames})
    if short:
        out.append(f"the grid runs {short} frames, the study {spec.frames}")
    return out


def check_study(out: str | Path, grid: str | Path | None = None,
                methods: str | Path | None = None) -> list[str]:  # fmt: skip
    """:func:`describe` of the study in ``out``; a ValueError if its file is bad or, with
    ``grid``, if the grid's runs are not its design."""
    spec = load_study(out)
    lines = describe(spec)
    if grid is not None:
        diff = grid_differences(spec, grid, methods)
        if diff:
            more = f" (and {len(diff) - 5} more)" if len(diff) > 5 else ""
            raise ValueError(f"grid {str(grid)!r} is not the study's design: "
                             + "; ".join(diff[:5]) + more)  # fmt: skip
        lines.append(f"  the grid {grid} runs exactly this design")
    return lines
