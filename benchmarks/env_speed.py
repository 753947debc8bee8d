"""Steps/s of smile/HalfCheetahJoints-v0 through the PettingZoo dict API, side by side with
Gymnasium HalfCheetah-v5 (``gym.make``, with its default wrappers) and MaMuJoCo HalfCheetah 6x1
(Gymnasium-Robotics, ``pip install -e ".[bench]"``), in one process; and the same with
``partition="2x3"`` against MaMuJoCo's HalfCheetah 2x3.

Random actions are drawn up front (the same numbers for every contender); building the per-agent
action dict is part of the multi-agent API's cost and is timed. Episodes reset when they end.
Contenders run interleaved for ``--rounds`` rounds; the table shows the median of the rounds and
each contender's ratio to Gymnasium's single-agent rate, taken round by round (so that slow
drifts of a shared machine cancel) and reported as the median of the per-round ratios.

    python benchmarks/env_speed.py [--steps 5000] [--rounds 21] [--out FILE]
"""

from __future__ import annotations

import argparse
import functools
import os
import statistics
import sys
import time
import warnings
from collections.abc import Callable

import numpy as np

warnings.filterwarnings("ignore")


def _actions(steps: int, n: int = 6) -> np.ndarray:
    return np.random.default_rng(0).uniform(-1, 1, size=(steps, n)).astype(np.float32)


def bench_gymnasium(steps: int) -> float:
    import gymnasium as gym

    env = gym.make("HalfCheetah-v5")
    acts = _actions(steps)
    env.reset(seed=0)
    t0 = time.perf_counter()
    for t in range(steps):
        _, _, term, trunc, _ = env.step(acts[t])
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t0)


def bench_smile(steps: int, partition: str = "joints") -> float:
    import smile_marl

    # (the default is passed as no argument, so that code from before partitions runs this too)
    kwargs = {} if partition == "joints" else {"partition": partition}
    env = smile_marl.make("smile/HalfCheetahJoints-v0", **kwargs)
    agents = env.possible_agents
    # [T, n, A]: one (A,) array per agent and step (A = 1 per joint, 3 per leg for 2x3)
    acts = _actions(steps).reshape(steps, len(agents), -1)
    env.reset(seed=0)
    t0 = time.perf_counter()
    for t in range(steps):
        row = acts[t]
        _, _, _term, _trunc, _ = env.step(dict(zip(agents, row)))
        if not env.agents:
            env.reset()
    return steps / (time.perf_counter() - t0)


def bench_mamujoco(steps: int, partition: str = "6x1") -> float:
    from gymnasium_robotics import mamujoco_v1

    env = mamujoco_v1.parallel_env("HalfCheetah", partition)
    agents = env.possible_agents
    acts = _actions(steps).reshape(steps, len(agents), -1)
    env.reset(seed=0)
    t0 = time.perf_counter()
    for t in range(steps):
        row = acts[t]
        env.step(dict(zip(agents, row)))
        if not env.agents:
            env.reset()
    return steps / (time.perf_counter() - t0)


CONTENDERS: dict[str, Callable[[int], float]] = {
    "Gymnasium HalfCheetah-v5 (single agent, gym.make)": bench_gymnasium,
    "smile/HalfCheetahJoints-v0 (PettingZoo dict API, 6 agents)": bench_smile,
    "MaMuJoCo HalfCheetah 6x1 (PettingZoo dict API, 6 agents)": bench_mamujoco,
    "smile/HalfCheetahJoints-v0 partition=2x3 (2 agents of 3 actions)": functools.partial(
        bench_smile, partition="2x3"
    ),
    "MaMuJoCo HalfCheetah 2x3 (2 agents of 3 actions)": functools.partial(
        bench_mamujoco, partition="2x3"
    ),
}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--rounds", type=int, default=21)
    ap.add_argument("--out", default=None, help="also write the markdown table here")
    args = ap.parse_args(argv)

    available = {}
    for name, fn in CONTENDERS.items():
        try:
            fn(200)  # warm-up and availability check
            available[name] = fn
        except ImportError as err:
            print(f"skipping {name}: {err}", file=sys.stderr)
    rates: dict[str, list[float]] = {name: [] for name in available}
    for _ in range(args.rounds):
        for name, fn in available.items():
            rates[name].append(fn(args.steps))
    ref = rates[next(iter(available))]
    lines = [
        f"Steps/s, HalfCheetah, random actions, one process; {args.rounds} interleaved rounds of "
        f"{args.steps} steps ({os.cpu_count()} CPUs). Ratio: median over rounds of the rate "
        "divided by Gymnasium's rate in the same round (with its interquartile range).",
        "",
        "| contender | median steps/s | ratio to Gymnasium | ratio IQR |",
        "| --- | --- | --- | --- |",
    ]
    for name, r in rates.items():
        ratios = sorted(x / y for x, y in zip(r, ref))
        q1, q3 = np.percentile(ratios, [25, 75])
        lines.append(
            f"| {name} | {statistics.median(r):,.0f} | {statistics.median(ratios):.2f}× | "
            f"{q1:.2f}–{q3:.2f} |"
        )
    table = "\n".join(lines)
    print(table)
    if args.out:
        os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
        with open(args.out, "w") as f:
            f.write(table + "\n")


if __name__ == "__main__":
    main()
