"""Env-steps/s of the batched TorchRL env, side by side with the alternatives (HalfCheetah).

In one process, interleaved for ``--rounds`` rounds, random actions drawn up front:

* ``mujoco.rollout`` on the same model with 2 threads, 64 robots, one call for all steps: the
  physical limit (no per-step work at all);
* smile_marl's batched TorchRL env (``make_torchrl_env``) for N in ``--sizes``, stepped with
  ``step_and_maybe_reset`` exactly as TorchRL's collectors step it, and its numpy engine
  (``BatchedJointsEnv``) alone;
* a Gymnasium ``HalfCheetah-v5`` single-env loop;
* Gymnasium's vector envs, ``make_vec(..., vectorization_mode="sync" | "async")``, N = 64;
* TorchRL's ``SerialEnv`` (8 workers) and ``ParallelEnv`` (2 workers) over ``GymEnv``;
* MaMuJoCo HalfCheetah 6x1 (``pip install -e ".[bench]"``), one env, dict API.

Prints a table with the median env-steps/s over rounds and ratios to ``mujoco.rollout`` and to
the best Gymnasium vector env (targets at N = 64: ≥ 0.8× and ≥ 2×). The ratio to
``mujoco.rollout`` is paired: each round's rate over the same round's ``mujoco.rollout`` rate,
then the median and interquartile range over rounds, so that the shared machine's drift between
rounds cancels (single rates move by ±10% from run to run here; the paired ratios much less).

    python benchmarks/batched_env_speed.py [--steps 200] [--rounds 15] [--sizes 1 16 64 256]
    python benchmarks/batched_env_speed.py --env smile/CustomJoints-v0 [--xml-file robot.xml]

With ``--env`` another robot (your own: ``smile/CustomJoints-v0``, its default crawler or
``--xml-file``), only ``mujoco.rollout`` on that robot's model and smile_marl's envs run (the
Gymnasium and MaMuJoCo contenders are HalfCheetah's).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
import warnings
from collections.abc import Callable

import numpy as np

warnings.filterwarnings("ignore")
os.environ.setdefault("OMP_NUM_THREADS", "1")

ENV_ID = "smile/HalfCheetahJoints-v0"
ENV_KWARGS: dict = {}  # the robot's arguments (--xml-file)


def _acts(steps: int, n: int, per: int | None = None) -> np.ndarray:
    per = _n_agents() if per is None else per
    return np.random.default_rng(0).uniform(-1, 1, (steps, n, per)).astype(np.float32)


def _n_agents() -> int:
    import smile_marl

    return len(smile_marl.make(ENV_ID, **ENV_KWARGS).possible_agents)


def make_rollout(n: int = 64, nthread: int = 2) -> Callable[[int], float]:
    import mujoco
    from mujoco import rollout

    import smile_marl

    env = smile_marl.make(ENV_ID, **ENV_KWARGS)
    model, skip = env.model, env.robot.frame_skip
    datas = [mujoco.MjData(model) for _ in range(nthread)]
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.zeros(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, datas[0], state, spec)
    runner = rollout.Rollout(nthread=nthread)

    def run(steps: int) -> float:
        init = np.tile(state, (n, 1))
        ctrl = np.repeat(_acts(steps, n).transpose(1, 0, 2), skip, axis=1)  # frame_skip
        t0 = time.perf_counter()
        runner.rollout(model, datas, init, ctrl)
        return n * steps / (time.perf_counter() - t0)

    return run


def make_smile_torchrl(n: int) -> Callable[[int], float]:
    import torch

    import smile_marl

    env = smile_marl.make_torchrl_env(ENV_ID, num_envs=n, seed=0, nthread=2, **ENV_KWARGS)
    state = {"td": env.reset()}

    def run(steps: int) -> float:
        acts = torch.from_numpy(_acts(steps, n))[..., None]
        td = state["td"]
        t0 = time.perf_counter()
        for t in range(steps):
            td.set(("joint", "action"), acts[t])
            _, td = env.step_and_maybe_reset(td)
        state["td"] = td
        return n * steps / (time.perf_counter() - t0)

    return run


def make_smile_engine(n: int) -> Callable[[int], float]:
    from smile_marl.envs.batched import BatchedJointsEnv

    env = BatchedJointsEnv(ENV_ID, n, seed=0, nthread=2, **ENV_KWARGS)
    env.reset()

    def run(steps: int) -> float:
        acts = _acts(steps, n)
        t0 = time.perf_counter()
        for t in range(steps):
            out = env.step(acts[t])
            done = out.terminated | out.truncated
            if done.any():
                env.reset(done)
        return n * steps / (time.perf_counter() - t0)

    return run


def make_gym_single() -> Callable[[int], float]:
    import gymnasium as gym

    env = gym.make("HalfCheetah-v5")
    env.reset(seed=0)

    def run(steps: int) -> float:
        acts = _acts(steps * 4, 1)[:, 0]
        t0 = time.perf_counter()
        for t in range(steps * 4):
            _, _, term, trunc, _ = env.step(acts[t])
            if term or trunc:
                env.reset()
        return steps * 4 / (time.perf_counter() - t0)

    return run


def make_gym_vec(mode: str, n: int = 64) -> Callable[[int], float]:
    import gymnasium as gym

    env = gym.make_vec("HalfCheetah-v5", num_envs=n, vectorization_mode=mode)
    env.reset(seed=0)

    def run(steps: int) -> float:
        acts = _acts(steps, n)
        t0 = time.perf_counter()
        for t in range(steps):
            env.step(acts[t])  # autoreset is built in
        return n * steps / (time.perf_counter() - t0)

    return run


def make_torchrl_batched(kind: str, workers: int) -> Callable[[int], float]:
    import torch
    from torchrl.envs import GymEnv, ParallelEnv, SerialEnv

    cls = SerialEnv if kind == "serial" else ParallelEnv
    env = cls(workers, lambda: GymEnv("HalfCheetah-v5"))
    state = {"td": env.reset()}

    def run(steps: int) -> float:
        acts = torch.from_numpy(_acts(steps, workers))
        td = state["td"]
        t0 = time.perf_counter()
        for t in range(steps):
            td.set("action", acts[t])
            _, td = env.step_and_maybe_reset(td)
        state["td"] = td
        return workers * steps / (time.perf_counter() - t0)

    run.close = env.close  # type: ignore[attr-defined]
    return run


def make_mamujoco() -> Callable[[int], float]:
    from gymnasium_robotics import mamujoco_v1

    env = mamujoco_v1.parallel_env("HalfCheetah", "6x1")
    agents = env.possible_agents
    env.reset(seed=0)

    def run(steps: int) -> float:
        acts = _acts(steps * 4, 6)[..., None]
        t0 = time.perf_counter()
        for t in range(steps * 4):
            env.step(dict(zip(agents, acts[t, :, :, 0])))
            if not env.agents:
                env.reset()
        return steps * 4 / (time.perf_counter() - t0)

    return run


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200, help="steps per round (per env)")
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 16, 64, 256])
    ap.add_argument("--env", default=ENV_ID, help="the robot (default HalfCheetah)")
    ap.add_argument("--xml-file", help="with --env smile/CustomJoints-v0: your MJCF file")
    args = ap.parse_args(argv)
    globals()["ENV_ID"] = args.env
    if args.xml_file:
        ENV_KWARGS["xml_file"] = args.xml_file
    cheetah = args.env == "smile/HalfCheetahJoints-v0"

    builders: dict[str, Callable[[], Callable[[int], float]]] = {
        "mujoco.rollout, 2 threads, N=64 (physical limit)": make_rollout,
    }
    for n in args.sizes:
        builders[f"smile_marl TorchRL env, N={n}"] = lambda n=n: make_smile_torchrl(n)
    builders["smile_marl numpy engine, N=64"] = lambda: make_smile_engine(64)
    if cheetah:
        builders["Gymnasium HalfCheetah-v5, one env"] = make_gym_single
        builders["Gymnasium make_vec sync, N=64"] = lambda: make_gym_vec("sync")
        builders["Gymnasium make_vec async, N=64"] = lambda: make_gym_vec("async")
        builders["TorchRL SerialEnv(8 x GymEnv)"] = lambda: make_torchrl_batched("serial", 8)
        builders["TorchRL ParallelEnv(2 x GymEnv)"] = lambda: make_torchrl_batched("parallel", 2)
        builders["MaMuJoCo HalfCheetah 6x1, one env"] = make_mamujoco

    runners: dict[str, Callable[[int], float]] = {}
    for name, build in builders.items():
        try:
            runner = build()
            runner(5)  # warm-up
            runners[name] = runner
        except Exception as err:  # noqa: BLE001 - report and go on without this contender
            print(f"skipping {name}: {type(err).__name__}: {err}", file=sys.stderr)
    rates: dict[str, list[float]] = {name: [] for name in runners}
    for _ in range(args.rounds):
        for name, runner in runners.items():
            rates[name].append(runner(args.steps))
    for runner in runners.values():
        getattr(runner, "close", lambda: None)()

    med = {name: statistics.median(r) for name, r in rates.items()}
    ref_rates = rates[next(iter(runners))]
    paired = {name: [v / r for v, r in zip(rs, ref_rates)] for name, rs in rates.items()}
    vec = [v for k, v in med.items() if k.startswith("Gymnasium make_vec")]
    best_vec = max(vec) if vec else float("nan")
    what = args.env + (f" ({args.xml_file})" if args.xml_file else "")
    print(
        f"{what} env-steps/s, random actions; median of {args.rounds} interleaved rounds "
        f"({os.cpu_count()} CPUs)"
    )
    print(
        "| contender | env-steps/s | ratio to mujoco.rollout (paired; IQR) "
        "| ratio to best Gymnasium vector env |"
    )
    print("| --- | --- | --- | --- |")
    for name, v in med.items():
        q1, q2, q3 = statistics.quantiles(paired[name], n=4) if args.rounds > 1 else [v] * 3
        q2 = statistics.median(paired[name])
        to_vec = f"{v / best_vec:.2f}×" if vec else "–"
        print(f"| {name} | {v:,.0f} | {q2:.2f}× ({q1:.2f}–{q3:.2f}) | {to_vec} |")


if __name__ == "__main__":
    main()
