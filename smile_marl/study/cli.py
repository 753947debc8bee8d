"""``python -m smile_marl.study``: check a study's file, export its runs, derive its results table,
regenerate its report, recompute its graph diagnostics from the stored rows, compare two
exports.

A study is a folder (``docs/study`` is the first one) holding its ``study.yml`` (design and
hypotheses: :mod:`smile_marl.study.spec`), ``REGISTRATION.md`` (the registered commit) and the
exported ``runs/*.json``; every command takes it as ``--out``."""

from __future__ import annotations

import argparse

from smile_marl.study.export import derive_results, export

__all__ = ["main"]


def main(argv: list[str] | None = None) -> None:
    from smile_marl.errors import exit_on_user_error

    ap = argparse.ArgumentParser(
        prog="python -m smile_marl.study", description=__doc__.splitlines()[0].strip("`")
    )
    sub = ap.add_subparsers(dest="command", required=True)
    chk = sub.add_parser("check", help="read and check the study's study.yml (and its grid)")
    chk.add_argument("--out", default="docs/study")
    chk.add_argument("--grid", help="a smile-grid file whose runs must be the study's design")
    chk.add_argument("--methods", help="the grid's methods file (default: smile-grid's)")
    ex = sub.add_parser("export", help="export the finished runs under --root")
    ex.add_argument("--root", required=True)
    ex.add_argument("--out", default="docs/study")
    res = sub.add_parser("results", help="derive results.csv from the run JSONs")
    res.add_argument("--out", default="docs/study")
    rep = sub.add_parser(
        "report", help="regenerate the report (README.md, SUMMARY.md, plots) from the JSONs"
    )
    rep.add_argument("--out", default="docs/study")
    doi = sub.add_parser(
        "doi", help="recompute the graph diagnostics from the stored per-step rows (doi_rows/)"
    )
    doi.add_argument("--out", default="docs/study")
    cmp = sub.add_parser("compare", help="compare the numbers of two exports of the same runs")
    cmp.add_argument("a", help="a folder of run JSONs (e.g. docs/study/first_registration/runs)")
    cmp.add_argument("b", help="another (e.g. docs/study/runs)")
    args = ap.parse_args(argv)
    with exit_on_user_error("smile_marl.study"):
        if args.command == "check":
            from smile_marl.study.check import check_study

            print("\n".join(check_study(args.out, args.grid, args.methods)))
        elif args.command == "export":
            paths = export(args.root, args.out)
            print(f"smile_marl.study: {len(paths)} run(s) exported to {args.out}/runs")
        elif args.command == "compare":
            from smile_marl.study.reproduce import compare_exports

            _verdicts(compare_exports(args.a, args.b), "in both are identical", marks=False)
        elif args.command == "doi":
            from smile_marl.study.doi import rederive

            _verdicts(rederive(args.out), "re-derive from their rows", marks=True)
        elif args.command == "results":
            print(f"smile_marl.study: {derive_results(args.out)}")
        else:
            from smile_marl.study.report import write_report

            write_report(args.out)
            print(f"smile_marl.study: report in {args.out}/README.md")


def _verdicts(rows: list[tuple[str, bool, str]], what: str, *, marks: bool) -> None:
    """Print ``(run, same, detail)`` rows and their count; exit 1 unless every run is the same."""
    for name, ok, detail in rows:
        mark = ("same: " if ok else "DIFFERENT: ") if marks else ""
        print(f"  {name}: {mark}{detail}")
    same = sum(ok for _, ok, _ in rows)
    print(f"smile_marl.study: {same} of {len(rows)} run(s) {what}")
    if same != len(rows):
        raise SystemExit(1)
