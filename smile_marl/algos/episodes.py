"""What every learning rule shares at the end of a run and for whole-robot episodes: the batched
simulator from the settings, one deterministic episode per sub-env, the final summary and the
learning curve."""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["batched_env", "finish_run", "play_episodes", "plot_learning_curve", "summary"]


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


def finish_run(
    run_dir: Path, result: dict[str, Any], logger: Any, evals: Any, *, iteration: int
) -> dict[str, Any]:
    """Record the final evaluation in ``evals.jsonl`` (unless the last iteration's periodic
    evaluation was it), write ``eval.json``, close the logger, draw the curve, print the result."""
    last = evals.last
    if last is None or last["frames"] != result["frames"]:
        evals.record(iteration, result["frames"], result, final=True)
    tmp = run_dir / "eval.json.tmp"
    tmp.write_text(json.dumps(result, indent=2))
    os.replace(tmp, run_dir / "eval.json")
    logger.close()
    plot_learning_curve(run_dir)
    print(
        f"{result['env']} {result['method']} seed={result['seed']}: final evaluation return "
        f"{result['mean']:.1f} ± {result['std']:.1f} over {result['episodes']} episodes "
        f"({result['frames']:,} frames)\nrun files: {run_dir}"
    )
    return result


def plot_learning_curve(run_dir: Path) -> None:
    """``learning_curve.png``: training episodes' returns and every evaluation, against frames."""
    import csv

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(run_dir / "metrics.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["charts/episodic_return"]]
    fig, ax = plt.subplots(figsize=(6, 3.5))
    if rows:
        ax.plot(
            [float(r["frames"]) for r in rows],
            [float(r["charts/episodic_return"]) for r in rows],
            label="training episodes",
        )
    path = run_dir / "evals.jsonl"
    evals = [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []
    periodic = [e for e in evals if not e["final"]]
    if periodic:
        ax.errorbar(
            [e["frames"] for e in periodic],
            [e["mean"] for e in periodic],
            yerr=[e["std"] for e in periodic],
            fmt=".",
            label="evaluations",
        )
    final = [e for e in evals if e["final"]]
    if final:
        e = final[-1]
        ax.errorbar([e["frames"]], [e["mean"]], yerr=[e["std"]], fmt="o", label="final eval")
    ax.set_xlabel("frames")
    ax.set_ylabel("episodic return")
    ax.set_title(run_dir.name, fontsize=8)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(run_dir / "learning_curve.png", dpi=120)
    plt.close(fig)
