"""Whole-robot episodes, as the rules that act on the robot's state share them: the batched
simulator from the settings, one deterministic episode per sub-env, the final summary."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["batched_env", "play_episodes", "summary"]


def batched_env(s: Any, num_envs: int, *, seed: int) -> Any:
    """The numpy batched simulator for the run's robot (``s``: the run's TrainSettings)."""
    from smile_marl.envs.batched import BatchedJointsEnv

    return BatchedJointsEnv(
        s.env_id, num_envs, seed=seed, max_cycles=s.max_cycles, nthread=s.threads, **s.env_kwargs
    )


def play_episodes(
    env: Any, act: Callable[[np.ndarray], np.ndarray]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One episode per sub-env of ``env`` with ``act(states [N, S]) → actions [N, A]``.

    Sub-envs that finish are reset (so stepping stays legal) and no longer count. Returns the
    returns ``[N]``, the lengths ``[N]`` and the states acted on (``[frames, S]``).
    """
    N = env.num_envs
    env.reset()
    state = env.state()
    alive = np.ones(N, dtype=bool)
    returns, lengths = np.zeros(N), np.zeros(N, dtype=np.int64)
    seen = []
    while alive.any():
        seen.append(state[alive])
        step = env.step(np.asarray(act(state), dtype=np.float64))
        returns[alive] += step.reward[alive]
        lengths[alive] += 1
        ended = step.terminated | step.truncated
        alive &= ~ended
        if ended.any():
            env.reset(ended)
        state = env.state()
    return returns, lengths, np.concatenate(seen)


def summary(s: Any, method: str, returns: Any, *, frames: int) -> dict[str, Any]:
    """``eval.json``'s content: the final deterministic evaluation of a run."""
    vals = np.asarray(returns, dtype=np.float64)
    return {
        "env": s.env_id,
        "method": method,
        "loss": s.loss,
        "view": s.view,
        "seed": s.seed,
        "frames": frames,
        "episodes": len(vals),
        "mean": float(vals.mean()),
        "std": float(vals.std()),
        "returns": vals.tolist(),
    }
