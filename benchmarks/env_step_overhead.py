"""Per-step cost outside the simulator: Gymnasium HalfCheetah-v5 vs smile/HalfCheetahJoints-v0.

``mujoco.mj_step`` is replaced by a stub that only advances ``data.time`` (so physics cost is
zero and what remains is each API's own Python work), then three contenders run back to back:

* Gymnasium ``HalfCheetah-v5`` through ``gym.make`` (one action array, one observation);
* ``smile/HalfCheetahJoints-v0`` through the PettingZoo dict API (6 actions in, 6 observations,
  6 infos and 3 dicts out, with validation, clipping and instability checks);
* a *floor*: the same dict-API work written inline in one function with no validation messages,
  no hooks and no method calls, i.e. the least any pure-Python implementation of this API pays.

It prints microseconds per step (median of rounds). Whatever is left above the floor is ours to
remove; the floor minus Gymnasium is the cost of the multi-agent dict API itself.

    python benchmarks/env_step_overhead.py [--steps 20000] [--rounds 7]
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
import warnings

import mujoco
import numpy as np

warnings.filterwarnings("ignore")


def _stub_step(model: mujoco.MjModel, data: mujoco.MjData, nstep: int = 1) -> None:
    data.time += nstep * model.opt.timestep


def _gymnasium(steps: int, acts: np.ndarray) -> float:
    import gymnasium as gym

    env = gym.make("HalfCheetah-v5")
    env.reset(seed=0)
    t0 = time.perf_counter()
    for t in range(steps):
        _, _, term, trunc, _ = env.step(acts[t])
        if term or trunc:
            env.reset()
    return (time.perf_counter() - t0) / steps * 1e6


def _smile(steps: int, acts: np.ndarray) -> float:
    import smile_marl

    env = smile_marl.make("smile/HalfCheetahJoints-v0")
    agents = env.possible_agents
    per_agent = acts[:, :, None]
    env.reset(seed=0)
    t0 = time.perf_counter()
    for t in range(steps):
        env.step(dict(zip(agents, per_agent[t])))
        if not env.agents:
            env.reset()
    return (time.perf_counter() - t0) / steps * 1e6


def _floor(steps: int, acts: np.ndarray) -> float:
    import smile_marl

    env = smile_marl.make("smile/HalfCheetahJoints-v0")
    env.reset(seed=0)
    m, d = env.model, env.data
    agents, n, idx = env.possible_agents, 6, env.layout.obs_index
    lo, hi, wn, dt = env._ctrl_lo32, env._ctrl_hi32, d.warning.number, env.dt
    square, add_reduce, f32, cat = np.square, np.add.reduce, np.float32, np.concatenate
    false = dict.fromkeys(agents, False)

    def step(actions: dict) -> tuple:
        arr = np.array([actions[a] for a in agents])
        if arr.shape != (n, 1) or arr.dtype.kind != "f":
            raise ValueError
        flat = arr.reshape(n)
        if not math.isfinite(sum(flat.tolist())):
            raise ValueError
        a = np.minimum(np.maximum(flat, lo), hi)
        before, bad = d.qpos[0], wn[3] + wn[4] + wn[5]
        d.ctrl[:] = a
        mujoco.mj_step(m, d, nstep=5)
        after = d.qpos[0]
        v = (after - before) / dt
        state = cat((d.qpos[1:], d.qvel))
        unstable = wn[3] + wn[4] + wn[5] != bad or not math.isfinite(sum(state.tolist()))
        fwd, ctrl = 1.0 * v, 0.1 * add_reduce(square(a), None)
        r = float(fwd - ctrl)
        info = {
            "x_position": after,
            "x_velocity": v,
            "reward_forward": fwd,
            "reward_ctrl": -ctrl,
            "unstable": unstable,
        }
        copy = info.copy
        return (
            dict(zip(agents, state.astype(f32).take(idx))),
            dict.fromkeys(agents, r),
            false.copy(),
            false.copy(),
            {x: copy() for x in agents},
        )

    per_agent = acts[:, :, None]
    t0 = time.perf_counter()
    for t in range(steps):
        step(dict(zip(agents, per_agent[t])))
    return (time.perf_counter() - t0) / steps * 1e6


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--rounds", type=int, default=7)
    args = ap.parse_args(argv)
    acts = np.random.default_rng(0).uniform(-1, 1, (args.steps, 6)).astype(np.float32)
    real = mujoco.mj_step
    mujoco.mj_step = _stub_step
    try:
        res: dict[str, list[float]] = {"gymnasium": [], "smile": [], "floor": []}
        for _ in range(args.rounds):
            res["gymnasium"].append(_gymnasium(args.steps, acts))
            res["smile"].append(_smile(args.steps, acts))
            res["floor"].append(_floor(args.steps, acts))
    finally:
        mujoco.mj_step = real
    med = {k: statistics.median(v) for k, v in res.items()}
    print(f"Per-step cost outside mj_step, µs (median of {args.rounds} rounds of {args.steps}):")
    print("| contender | µs/step | ratio to Gymnasium |")
    print("| --- | --- | --- |")
    names = {
        "gymnasium": "Gymnasium HalfCheetah-v5 (gym.make, one array)",
        "smile": "smile/HalfCheetahJoints-v0 (dict API, 6 agents)",
        "floor": "floor: the same dict-API work inlined, no checks' messages or hooks",
    }
    for k, name in names.items():
        print(f"| {name} | {med[k]:.1f} | {med[k] / med['gymnasium']:.2f}× |")


if __name__ == "__main__":
    main()
