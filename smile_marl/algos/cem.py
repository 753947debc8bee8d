"""The cross-entropy method (CEM), the paper's gradient-free baseline, on the whole robot.

A linear policy ``a = tanh(W·ŝ + b)`` on the normalised robot state ``ŝ`` (running mean and
variance of every state visited, as in ARS), with a diagonal Gaussian over ``θ = (W, b)``. Each
generation samples ``population`` candidates ``θ_k = μ + σ·ε_k``, runs one episode of each, all at
once, in the batched simulator (sub-env ``k`` plays candidate ``k``), and refits ``μ, σ`` to the
``elite_fraction`` best, adding ``extra_std`` (decaying linearly to 0) to ``σ`` so the search
does not collapse early. Frames are the robot steps of the episodes played.

The run dir holds what ``smile-train`` writes for any method (resolved config, ``metrics.csv``,
atomic checkpoints with exact resume, ``eval.json`` from the mean policy ``μ``, the curve).
Configured by ``algo=cem`` (``configs/algo/cem.yaml``) with ``env.view=robot doi=none``.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from smile_marl.algos.episodes import batched_env, finish_run, play_episodes, summary
from smile_marl.algos.evaluation import EVAL_SEED_OFFSET

__all__ = ["CEMSettings", "run_cem"]


@dataclass(frozen=True)
class CEMSettings:
    population: int
    elite_fraction: float
    init_std: float
    extra_std: float

    @property
    def elites(self) -> int:
        return max(1, round(self.population * self.elite_fraction))


def cem_settings(cfg: Any) -> CEMSettings:
    """``algo.cem.*``, validated before any work starts; a ValueError names the key."""
    from smile_marl.algos.config import get_int, get_setting

    def num(key: str, low: float, high: float = math.inf) -> float:
        v = get_setting(cfg, f"algo.cem.{key}")
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not low <= v <= high:
            raise ValueError(
                f"config algo.cem.{key}: expected a number in [{low}, {high}], got {v!r}"
            )
        return float(v)

    pop = get_int(cfg, "algo.cem.population", minimum=2)
    return CEMSettings(
        population=pop,
        elite_fraction=num("elite_fraction", 1.0 / pop, 1.0),
        init_std=num("init_std", 1e-6),
        extra_std=num("extra_std", 0.0),
    )


class _Policy:
    """``tanh(W ŝ + b)`` for a batch of parameter vectors ``θ [K, S·A + A]``."""

    def __init__(self, state_dim: int, action_dim: int) -> None:
        self.S, self.A = state_dim, action_dim
        self.dim = state_dim * action_dim + action_dim

    def __call__(self, theta: np.ndarray, s: np.ndarray) -> np.ndarray:
        W = theta[:, : self.S * self.A].reshape(-1, self.A, self.S)
        b = theta[:, self.S * self.A :]
        return np.tanh(np.einsum("kas,ks->ka", W, s) + b)


class _StateNorm:
    def __init__(self, dim: int) -> None:
        self.mean, self.var, self.count = np.zeros(dim), np.ones(dim), 1e-4

    def update(self, x: np.ndarray) -> None:
        n = x.shape[0]
        if n == 0:
            return
        m, v = x.mean(0), x.var(0)
        delta, total = m - self.mean, self.count + n
        self.mean = self.mean + delta * n / total
        self.var = (self.var * self.count + v * n + delta**2 * self.count * n / total) / total
        self.count = total

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return np.clip((x - self.mean) / np.sqrt(self.var + 1e-8), -10.0, 10.0)


def _episodes(
    env: Any, policy: _Policy, theta: np.ndarray, norm: _StateNorm
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One episode per sub-env with candidate ``theta[k]``: (returns, lengths, states)."""
    return play_episodes(env, lambda state: policy(theta, norm(state)))


def run_cem(opened: Any, s: Any, c: CEMSettings) -> dict[str, Any]:
    """Train with CEM (``algo.loss=cem``) in the run dir ``opened`` (``smile-train``'s)."""
    from smile_marl.algos import logging as metric_log
    from smile_marl.algos.checkpoint import save_checkpoint

    run_dir, ckpt_path, resolved = opened.run_dir, opened.checkpoint_path, opened.resolved
    env = batched_env(s, c.population, seed=s.seed)
    S, A = env.layout.state_dim, env.n_agents
    policy = _Policy(S, A)
    rng = np.random.default_rng(s.seed)
    mu, sigma = np.zeros(policy.dim), np.full(policy.dim, c.init_std)
    norm = _StateNorm(S)
    gen, frames, elapsed = 0, 0, 0.0
    ck = opened.checkpoint
    if ck is not None:
        mu, sigma, gen, frames, elapsed = (
            ck["mu"],
            ck["sigma"],
            ck["generation"],
            ck["frames"],
            ck["elapsed"],
        )
        norm.mean, norm.var, norm.count = ck["norm"]
        rng.bit_generator.state = ck["rng"]
    evals = metric_log.EvalLog(run_dir, s.eval_every, resume_from=gen if ck else None)

    def evaluate_mean() -> dict[str, Any]:
        """The mean policy ``μ``'s deterministic returns on the held-out evaluation seeds."""
        eval_env = batched_env(s, s.eval_episodes, seed=s.seed + EVAL_SEED_OFFSET)
        rets, _, _ = _episodes(eval_env, policy, np.repeat(mu[None], s.eval_episodes, 0), norm)
        eval_env.close()
        return summary(s, "cem", rets, frames=frames)

    def checkpoint() -> None:
        save_checkpoint(
            {
                "generation": gen,
                "frames": frames,
                "elapsed": elapsed,
                "mu": mu,
                "sigma": sigma,
                "norm": (norm.mean, norm.var, norm.count),
                "rng": rng.bit_generator.state,
                "env_id": s.env_id,
                "method": s.method,
                "loss": "cem",
                "config": resolved,
            },
            ckpt_path,
        )

    if ck is None:
        checkpoint()  # the run can resume from its first moment
    logger = opened.open_logger(s, resume_from=gen if ck is not None else None)
    last = None
    while frames < s.total_frames:
        t0 = time.perf_counter()
        progress = min(1.0, frames / s.total_frames)
        std = np.sqrt(sigma**2 + (c.extra_std * (1.0 - progress)) ** 2)
        theta = mu + std * rng.standard_normal((c.population, policy.dim))
        env.seed(s.seed + 1 + gen * c.population)  # new initial states every generation
        returns, lengths, seen = _episodes(env, policy, theta, norm)
        norm.update(seen)
        elite = theta[np.argsort(-returns)[: c.elites]]
        mu, sigma = elite.mean(0), elite.std(0)
        gen += 1
        before, frames = frames, frames + int(lengths.sum())
        dt = time.perf_counter() - t0
        elapsed += dt
        last = float(returns.mean())
        eval_mean = None
        if evals.due(before, frames, last=frames >= s.total_frames):
            result = evaluate_mean()
            evals.record(gen, frames, result, final=frames >= s.total_frames)
            eval_mean = result["mean"]
        logger.log(
            {
                "iteration": gen,
                "frames": frames,
                "time": round(elapsed, 3),
                "charts/episodic_return": last,
                "charts/episodic_length": float(lengths.mean()),
                "charts/episodes": c.population,
                "charts/SPS": lengths.sum() / dt,
                "eval/return_mean": eval_mean,
                "time/collect": dt,
                "time/update": 0.0,
            }
        )
        est = max(gen, math.ceil(s.total_frames / max(1, frames / gen)))
        if s.progress:
            metric_log.print_progress(gen, est, frames, lengths.sum() / dt, last)
        if gen % s.checkpoint_every == 0 or frames >= s.total_frames:
            checkpoint()
    if s.progress:
        sys.stderr.write("\n")
    env.close()

    result = evals.final(frames, evaluate_mean)
    return finish_run(run_dir, result, logger, evals, iteration=gen)
