"""``smile-grid``: run, inspect and report the method × robot × seed comparison.

    smile-grid run [--grid FILE] [--envs …] [--methods …] [--seeds …] [--frames N] [--jobs K]
    smile-grid run … --launcher ray [--address ADDR] [--cpus-per-run K]    (each run a Ray task)
    smile-grid status [same selection options]
    smile-grid stop [--grid FILE | --root DIR] [--now]
    smile-grid report [--grid FILE] [--root DIR] [--out DIR]   (default: the grid file's)

``run`` skips finished runs (and those already published in the results folder), resumes partial
ones and starts the rest, ``--jobs`` at a time; Ctrl-C or SIGTERM stops them cleanly, and the
next ``run`` continues. ``stop`` asks the grids running under a root to start nothing new and
exit when their running runs end (``--now``: stop those too, to be resumed). ``report``
aggregates whatever has finished, keeping what was published before.
"""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

from smile_marl.errors import exit_on_user_error
from smile_marl.experiments.grid import (
    DEFAULT_GRID,
    DEFAULT_METHODS,
    LEFT_ALONE,
    Grid,
    RunSpec,
    config_changes,
    describe_changes,
    load_grid,
    load_methods,
    method_overrides,
    plan,
    request_stop,
    run_grid,
)

__all__ = ["main"]


def _selection(p: argparse.ArgumentParser) -> None:
    p.add_argument("--grid", default=str(DEFAULT_GRID), help="grid file (default: the paper's)")
    p.add_argument("--methods-file", default=str(DEFAULT_METHODS), help="methods file")
    p.add_argument("--root", help="runs folder (default: the grid file's root)")
    p.add_argument(
        "--results",
        help="published results; runs finished there count as done (default: the grid file's)",
    )
    p.add_argument("--envs", nargs="+", help="only these robots")
    p.add_argument("--methods", nargs="+", help="only these methods")
    p.add_argument("--seeds", nargs="+", type=int, help="only these seeds (no extra seeds)")
    p.add_argument("--frames", type=int, help="total_frames of every run")


def _plan(args: argparse.Namespace) -> tuple[Grid, list[RunSpec]]:
    grid = load_grid(
        args.grid,
        root=args.root,
        results=args.results,
        envs=args.envs,
        methods=args.methods,
        seeds=args.seeds,
        frames=args.frames,
    )
    if args.seeds is not None:
        grid.extra_seeds = {}
    return grid, plan(grid, load_methods(args.methods_file))


def _warn_other_config(runs: list, methods: dict) -> None:
    """Say which reported run dirs hold other settings than their method asks for now."""
    import sys

    for r in runs:
        if r.method not in methods:
            continue
        overrides = method_overrides(methods[r.method], r.env)
        changes = config_changes(r.run_dir, r.env, r.seed, overrides)
        if changes:
            print(
                f"smile-grid report: warning: {r.run_dir} is reported as {r.method!r} but was "
                f"run with other settings ({describe_changes(changes)})",
                file=sys.stderr,
            )


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="smile-grid", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run the grid (skip done, resume partial)")
    _selection(run)
    run.add_argument("--jobs", type=int, default=1, help="runs at a time (default 1)")
    run.add_argument("--threads", type=int, help="threads per run (default: cores / jobs)")
    run.add_argument("--launcher", choices=("local", "ray"), default="local",
                     help="local: a process pool here (default); ray: each run a Ray task "
                     "(pip install 'smile-marl[ray]')")  # fmt: skip
    run.add_argument(
        "--address",
        help="with --launcher ray: an existing Ray cluster ('auto', "
        "'host:6379', 'ray://host:10001'); default: a local Ray for the call",
    )
    run.add_argument(
        "--cpus-per-run", type=int, default=1,
        help="with --launcher ray: CPUs (and threads) per run (default 1)",
    )  # fmt: skip
    status = sub.add_parser("status", help="list the runs and their state")
    _selection(status)
    stop = sub.add_parser("stop", help="let the running grids finish their runs and start no more")
    stop.add_argument("--grid", default=str(DEFAULT_GRID), help="grid file (default: the paper's)")
    stop.add_argument("--root", help="runs folder (default: the grid file's root)")
    stop.add_argument(
        "--now",
        action="store_true",
        help="stop the running runs too (they resume from their last checkpoint next time)",
    )
    rep = sub.add_parser("report", help="aggregate finished runs into tables and plots")
    rep.add_argument(
        "--grid",
        default=str(DEFAULT_GRID),
        help="grid file: the default --root and --out, and the methods that get learning curves "
        "(default: the paper's; the tables hold every method)",
    )
    rep.add_argument("--root", help="runs folder (default: the grid file's root)")
    rep.add_argument("--out", help="results folder (default: the grid file's results)")
    rep.add_argument("--methods-file", default=str(DEFAULT_METHODS))
    rep.add_argument("--title", help="the README's title (default: the comparison's)")
    rep.add_argument("--source", help="what produced the runs, for the README's first line")
    rep.add_argument(
        "--fresh",
        action="store_true",
        help="only the runs under --root (default: also keep the runs already published in --out)",
    )
    args = ap.parse_args(argv)
    with exit_on_user_error("smile-grid"):
        _main(args)


def _main(args: argparse.Namespace) -> None:
    if args.command == "report":
        from smile_marl.experiments.report import collect, write_results

        methods = load_methods(args.methods_file)
        order = list(methods)
        grid = load_grid(args.grid)
        args.root = args.root or grid.root
        args.out = args.out or grid.results or "docs/results"
        runs = collect(args.root, published=None if args.fresh else args.out)
        _warn_other_config(runs, methods)
        extra = {"title": args.title} if args.title else {}
        if args.source:
            extra["source"] = args.source
        text = write_results(
            runs, args.out, methods_order=order, curve_methods=grid.methods, **extra
        )
        print(text)
        print(f"smile-grid: results in {Path(args.out)}")
        return
    if args.command == "stop":
        root = Path(args.root) if args.root else load_grid(args.grid).root
        runners = request_stop(root, now=args.now)
        if not runners:
            print(f"smile-grid: no grid is running in {root}")
            return
        what = "stopping now" if args.now else "to stop when their running runs end"
        where = ", ".join(r.describe() for r in runners)
        print(f"smile-grid: {len(runners)} grid(s) in {root} {what}: {where}")
        return
    grid, runs = _plan(args)
    if args.command == "status":
        for r in runs:
            state, note = r.state(), ""
            if state == "partial":  # how far it got
                note = f"  {r.frames_logged() or 0:,}/{r.frames:,} frames"
            who = r.holder() if r.run_dir.is_dir() else None
            if who is not None:
                note += f"  (running: {who})"
            elif state in LEFT_ALONE:
                note += "  (left alone: move the run dir away to run it)"
            print(f"{state:13s} {r.name}{note}")
        done = sum(r.finished for r in runs)
        print(f"smile-grid: {done}/{len(runs)} done in {grid.root}")
        return
    try:
        if args.launcher == "ray":
            outcome = _run_on_ray(args, runs)
        else:
            if args.address is not None or args.cpus_per_run != 1:
                raise ValueError("--address and --cpus-per-run go with --launcher ray")
            outcome = run_grid(runs, jobs=args.jobs, threads=args.threads)
    except KeyboardInterrupt:
        raise SystemExit(130) from None
    skipped = ("done", "running elsewhere", "stopped", *LEFT_ALONE)
    failed = [k for k, v in outcome.items() if v not in skipped]
    alone = [f"{k} ({v})" for k, v in outcome.items() if v in LEFT_ALONE]
    if alone:
        print(f"smile-grid: left alone (move their run dirs away to run them): {', '.join(alone)}")
    if failed:
        raise SystemExit(f"smile-grid: {len(failed)} run(s) failed: {failed}; see their .log")
    done = sum(v == "done" for v in outcome.values())
    if done == len(outcome):
        print(f"smile-grid: all {len(outcome)} runs done in {grid.root}")
        return
    left = Counter(v for v in outcome.values() if v != "done")
    why = ", ".join(f"{n} {v}" for v, n in sorted(left.items()))
    print(f"smile-grid: {done}/{len(outcome)} runs done in {grid.root}; not run: {why}")


def _run_on_ray(args: argparse.Namespace, runs: list[RunSpec]) -> dict[str, str]:
    import importlib.util

    if importlib.util.find_spec("ray") is None:
        raise ValueError(
            "--launcher ray: Ray is not installed; pip install 'smile-marl[ray]' (or use the "
            "local launcher, the default)"
        )
    if args.jobs != 1 or args.threads is not None:
        raise ValueError(
            "--jobs and --threads go with the local launcher; Ray runs as many runs at a time "
            "as its CPUs hold, each with --cpus-per-run threads"
        )
    from smile_marl.experiments.ray_launcher import run_grid_ray

    return run_grid_ray(runs, address=args.address, cpus_per_run=args.cpus_per_run)


if __name__ == "__main__":
    main()
