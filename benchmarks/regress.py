"""The three hot paths, each side by side with its reference, against the ratio it must hold.

    python benchmarks/regress.py [--rounds 11] [--only dict,batched,training]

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
"""

from __future__ import annotations

import argparse
import statistics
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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=11)
    ap.add_argument("--only", default=",".join(CHECKS), help="a comma-separated subset")
    args = ap.parse_args(argv)
    names = [n.strip() for n in args.only.split(",") if n.strip()]
    unknown = [n for n in names if n not in CHECKS]
    if unknown:
        ap.error(f"--only: unknown {unknown}; expected some of {list(CHECKS)}")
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
