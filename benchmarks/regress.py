"""The three hot paths, each side by side with its reference, against the ratio it must hold.

    python benchmarks/regress.py [--rounds 11] [--only dict,batched,training]
    python benchmarks/regress.py --baseline dd7e202 [--processes 4] [--tolerance 0.03]

* **dict**: the PettingZoo dict API (``smile/HalfCheetahJoints-v0``, random joint actions) over
  Gymnasium's single-agent ``HalfCheetah-v5``, steps/s (``benchmarks/env_speed.py``'s loops);
* **batched**: the batched TorchRL env at N=64 (``step_and_maybe_reset``) over
  ``mujoco.rollout``'s physical limit at N=64 (``benchmarks/batched_env_speed.py``'s);
* **training**: ``smile-train``'s default (A-PODT, HalfCheetah), whole loop frames/s, over
  TorchRL's single-agent PPO reference (``benchmarks/training_speed.py``'s).

Each ratio is the median over interleaved rounds of the pair measured back to back (these
machines are noisy: pause long runs with SIGSTOP first), printed with the floor recorded in
:data:`FLOORS` (docs/benchmarks.md: the figures measured before partitions, ``obs_k`` and
reward terms reached the hot path) and ``ok`` or ``BELOW``. Exits 1 if a ratio is below its
floor; a benchmark, not a test: CI never runs it.

A floor is a ratio measured on some day on a shared machine whose speed drifts: the same code
gives 0.6× one hour and 0.8× the next. ``--baseline REV`` therefore also measures the code of
commit ``REV`` (``dd7e202``: the last before partitions, ``obs_k`` and reward terms reached the
hot path, the code the floors were measured on) side by side: its tree is a git worktree in
``.bench/<REV>`` (made once), each tree's ratios come from ``--processes`` fresh processes per
tree, alternating (``PYTHONPATH`` names the tree whose ``smile_marl`` is measured; these
benchmark loops are the same for both), and each row prints both ratios and this code's over
the baseline's. With a baseline a hot path passes if it holds its floor *or* the baseline's ratio
measured alongside, within ``--tolerance`` (the process-to-process noise of a median here).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the sibling benchmarks

#: the ratio each hot path must hold (docs/benchmarks.md)
FLOORS = {"dict": 0.89, "batched": 0.81, "training": 3.76}


def _pairs(ours: Callable[[int], float], ref: Callable[[int], float], steps: int, rounds: int
           ) -> list[float]:  # fmt: skip
    ours(max(1, steps // 10)), ref(max(1, steps // 10))  # warm-up
    ratios = []
    for k in range(rounds):  # alternate which goes first
        if k % 2:
            b, a = ref(steps), ours(steps)
        else:
            a, b = ours(steps), ref(steps)
        ratios.append(a / b)
    return ratios


def dict_ratios(rounds: int) -> list[float]:
    import env_speed

    return _pairs(env_speed.bench_smile, env_speed.bench_gymnasium, 5000, rounds)


def batched_ratios(rounds: int) -> list[float]:
    import batched_env_speed as b

    return _pairs(b.make_smile_torchrl(64), b.make_rollout(64), 200, rounds)


def training_ratios(rounds: int) -> list[float]:
    import training_speed as t

    out = []
    for _ in range(max(1, rounds // 4)):  # a training round is minutes, not seconds
        ours, _, _ = t.smile_fps(3, "apodt")
        out.append(ours / t.reference_fps(3))
    return out


CHECKS = {"dict": dict_ratios, "batched": batched_ratios, "training": training_ratios}


REPO = Path(__file__).resolve().parents[1]


def _tree(rev: str) -> Path:
    """A worktree of commit ``rev`` in ``.bench/<rev>`` (made on first use)."""
    sha = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--verify", f"{rev}^{{commit}}"],
                         capture_output=True, text=True)  # fmt: skip
    if sha.returncode:
        raise SystemExit(f"regress.py: --baseline {rev!r}: not a commit of this repository")
    tree = REPO / ".bench" / sha.stdout.strip()[:12]
    if not (tree / "smile_marl").is_dir():
        subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(tree),
                        sha.stdout.strip()], check=True, capture_output=True)  # fmt: skip
    return tree


def _in_process(tree: Path, name: str, rounds: int) -> list[float]:
    """``name``'s paired ratios measured in a fresh process on ``tree``'s smile_marl."""
    out = subprocess.run(
        [sys.executable, str(Path(__file__).resolve()), "--only", name, "--rounds", str(rounds),
         "--json"],
        env={**os.environ, "PYTHONPATH": str(tree)}, capture_output=True, text=True, cwd=tree,
    )  # fmt: skip
    if out.returncode:
        raise SystemExit(f"regress.py: {name} on {tree} failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.splitlines()[-1])[name]


def _side_by_side(names: list[str], rev: str, rounds: int, processes: int, tolerance: float
                  ) -> int:  # fmt: skip
    base = _tree(rev)
    print(f"| hot path | this code | {rev} | this / {rev} | floor | |")
    print("| --- | --- | --- | --- | --- | --- |")
    failed = []
    for name in names:
        here: list[float] = []
        there: list[float] = []
        for k in range(processes):  # alternate which goes first
            for tree, into in ((REPO, here), (base, there))[:: 1 if k % 2 == 0 else -1]:
                into.append(statistics.median(_in_process(tree, name, rounds)))
        a, b = statistics.median(here), statistics.median(there)
        ok = a >= FLOORS[name] or a >= b * (1 - tolerance)
        failed += [] if ok else [name]
        spread = lambda xs: f"{min(xs):.3f}–{max(xs):.3f}"  # noqa: E731
        verdict = "ok" if ok else "BELOW"
        print(f"| {name} | {a:.3f}× ({spread(here)}) | {b:.3f}× ({spread(there)}) | "
              f"{a / b:.3f} | {FLOORS[name]:.2f}× | {verdict} |", flush=True)  # fmt: skip
    return 1 if failed else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=11)
    ap.add_argument("--only", default=",".join(CHECKS), help="a comma-separated subset")
    ap.add_argument("--baseline", metavar="REV", help="also measure commit REV, side by side")
    ap.add_argument("--processes", type=int, default=4, help="with --baseline: per tree")
    ap.add_argument("--tolerance", type=float, default=0.03, help="with --baseline")
    ap.add_argument("--json", action="store_true", help=argparse.SUPPRESS)  # (one process's)
    args = ap.parse_args(argv)
    names = [n.strip() for n in args.only.split(",") if n.strip()]
    unknown = [n for n in names if n not in CHECKS]
    if unknown:
        ap.error(f"--only: unknown {unknown}; expected some of {list(CHECKS)}")
    if args.json:
        print(json.dumps({name: CHECKS[name](args.rounds) for name in names}))
        return 0
    if args.baseline:
        return _side_by_side(names, args.baseline, args.rounds, args.processes, args.tolerance)
    below = []
    print("| hot path | median ratio | IQR | floor | |")
    print("| --- | --- | --- | --- | --- |")
    for name in names:
        ratios = sorted(CHECKS[name](args.rounds))
        med = statistics.median(ratios)
        q = statistics.quantiles(ratios, n=4) if len(ratios) > 1 else [med, med, med]
        ok = med >= FLOORS[name]
        below += [] if ok else [name]
        print(f"| {name} | {med:.3f}× | {q[0]:.3f}–{q[2]:.3f} | {FLOORS[name]:.2f}× | "
              f"{'ok' if ok else 'BELOW'} |", flush=True)  # fmt: skip
    return 1 if below else 0


if __name__ == "__main__":
    raise SystemExit(main())
