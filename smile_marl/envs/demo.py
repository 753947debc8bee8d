"""``smile-demo``: roll out random joint actions in a smile_marl env; print return and steps/s.

smile-demo [--env smile/HalfCheetahJoints-v0] [--episodes 3] [--seed 0] [--max-cycles 1000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import smile_marl


def rollout(env_id: str, *, episodes: int, seed: int, max_cycles: int) -> dict[str, float]:
    env = smile_marl.make(env_id, max_cycles=max_cycles)
    rng = np.random.default_rng(seed)
    lows = np.array([env.action_space(a).low for a in env.possible_agents])
    highs = np.array([env.action_space(a).high for a in env.possible_agents])
    returns, steps = [], 0
    start = time.perf_counter()
    for ep in range(episodes):
        env.reset(seed=seed + ep)
        total = 0.0
        while env.agents:
            act = rng.uniform(lows, highs).astype(np.float32)
            _, rewards, *_ = env.step(dict(zip(env.agents, act)))
            total += rewards[env.possible_agents[0]]
            steps += 1
        returns.append(total)
    elapsed = time.perf_counter() - start
    return {
        "agents": len(env.possible_agents),
        "mean_return": float(np.mean(returns)),
        "steps": steps,
        "steps_per_s": steps / elapsed,
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="smile-demo", description=__doc__.splitlines()[0])
    ap.add_argument(
        "--env", default="smile/HalfCheetahJoints-v0", choices=smile_marl.registered_ids()
    )
    ap.add_argument("--episodes", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--max-cycles", type=int, default=1000)
    args = ap.parse_args(argv)
    if args.episodes < 1:
        ap.error("--episodes must be >= 1")
    r = rollout(args.env, episodes=args.episodes, seed=args.seed, max_cycles=args.max_cycles)
    print(
        f"{args.env}: {r['agents']} agents, random joint actions, {args.episodes} episode(s)\n"
        f"  mean episode return: {r['mean_return']:.1f}\n"
        f"  steps/s (PettingZoo dict API, one process): {r['steps_per_s']:,.0f} "
        f"over {r['steps']} steps"
    )


if __name__ == "__main__":
    main()
