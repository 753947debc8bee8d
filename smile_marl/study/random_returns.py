"""The uniform-random policy's evaluation returns: the zero of the study's normalised scores.

    python -m smile_marl.study.random_returns [--study docs/study] [--episodes 20] [--seed 100]

For each robot of the study (its ``study.yml``'s ``robots``: what their ``random_return`` is),
``episodes`` episodes of uniformly random actions in the control
range, on the held-out evaluation seeds of run seed ``seed`` (env seeds ``seed + 10000 + k``, as
``smile-train``'s evaluation), actions drawn from ``numpy.random.default_rng(seed)``. Prints one
line per robot and the mean; needs only the env half (numpy, mujoco).
"""

from __future__ import annotations

import argparse

import numpy as np

from smile_marl.envs.batched import BatchedJointsEnv

__all__ = ["random_returns"]


def random_returns(env_id: str, *, episodes: int = 20, seed: int = 100) -> np.ndarray:
    """One return per episode of the uniform-random policy (``[episodes]``)."""
    env = BatchedJointsEnv(env_id, episodes, seed=seed + 10_000, max_cycles=1000, nthread=1)
    rng = np.random.default_rng(seed)
    env.reset()
    alive = np.ones(episodes, dtype=bool)
    returns = np.zeros(episodes)
    while alive.any():
        action = rng.uniform(env.ctrl_low, env.ctrl_high, (episodes, env.n_agents))
        step = env.step(action)
        returns[alive] += step.reward[alive]
        ended = step.terminated | step.truncated
        alive &= ~ended
        if ended.any():
            env.reset(ended)
    env.close()
    return returns


def main(argv: list[str] | None = None) -> None:
    from smile_marl.errors import exit_on_user_error
    from smile_marl.study.spec import load_study

    ap = argparse.ArgumentParser(prog="python -m smile_marl.study.random_returns")
    ap.add_argument("--study", default="docs/study", help="the study's folder (its study.yml)")
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--seed", type=int, default=100)
    args = ap.parse_args(argv)
    with exit_on_user_error("smile_marl.study.random_returns"):
        robots = load_study(args.study).robots
    for name, robot in robots.items():
        r = random_returns(robot.env, episodes=args.episodes, seed=args.seed)
        print(f"{name:12s} mean {r.mean():9.2f}  std {r.std():8.2f}  ({args.episodes} episodes)")


if __name__ == "__main__":
    main()
