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
import time
from typing import Any

import numpy as np

from smile_marl.algos.episodes import batched_env, play_episodes, summary
from smile_marl.algos.evaluation import EVAL_SEED_OFFSET
from smile_marl.algos.rule_configs import CEMSettings

__all__ = ["run_cem"]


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


class _Search:
    """The search distribution: mean ``mu`` and std ``sigma`` over ``θ``."""

    def __init__(self, dim: int, init_std: float) -> None:
        self.mu, self.sigma = np.zeros(dim), np.full(dim, init_std)


def run_cem(opened: Any, s: Any, c: CEMSettings) -> dict[str, Any]:
    """Train with CEM (``algo.loss=cem``) in the run dir ``opened`` (``smile-train``'s)."""
    from smile_marl.algos.skeleton import NumpyGenerator, RunSkeleton, StateHooks, seed_run

    seed_run(s)
    env = batched_env(s, c.population, seed=s.seed)
    S, A = env.layout.state_dim, env.n_agents
    policy = _Policy(S, A)
    rng = np.random.default_rng(s.seed)
    search = _Search(policy.dim, c.init_std)
    norm = _StateNorm(S)

    def evaluate_mean(frames: int) -> dict[str, Any]:
        """The mean policy ``μ``'s deterministic returns on the held-out evaluation seeds."""
        eval_env = batched_env(s, s.eval_episodes, seed=s.seed + EVAL_SEED_OFFSET)
        mus = np.repeat(search.mu[None], s.eval_episodes, 0)
        rets, _, _ = _episodes(eval_env, policy, mus, norm)
        eval_env.close()
        return summary(s, "cem", rets, frames=frames)

    def set_norm(state: Any) -> None:
        norm.mean, norm.var, norm.count = state

    run = RunSkeleton(
        opened,
        s,
        components={
            "mu": StateHooks(lambda: search.mu, lambda v: setattr(search, "mu", v)),
            "sigma": StateHooks(lambda: search.sigma, lambda v: setattr(search, "sigma", v)),
            "norm": StateHooks(lambda: (norm.mean, norm.var, norm.count), set_norm),
            "rng": NumpyGenerator(rng),
        },
        evaluate=evaluate_mean,
        metadata={"loss": "cem"},
    )
    last = None
    while run.frames < s.total_frames:
        t0 = time.perf_counter()
        frames = run.frames
        progress = min(1.0, frames / s.total_frames)
        std = np.sqrt(search.sigma**2 + (c.extra_std * (1.0 - progress)) ** 2)
        theta = search.mu + std * rng.standard_normal((c.population, policy.dim))
        env.seed(s.seed + 1 + run.iteration * c.population)  # new initial states every generation
        returns, lengths, seen = _episodes(env, policy, theta, norm)
        norm.update(seen)
        elite = theta[np.argsort(-returns)[: c.elites]]
        search.mu, search.sigma = elite.mean(0), elite.std(0)
        frames += int(lengths.sum())
        dt = time.perf_counter() - t0
        last = float(returns.mean())
        gen = run.iteration + 1
        run.end_iteration(
            {
                "charts/episodic_return": last,
                "charts/episodic_length": float(lengths.mean()),
                "charts/episodes": c.population,
                "charts/SPS": lengths.sum() / dt,
                "time/collect": dt,
                "time/update": 0.0,
            },
            frames=frames,
            seconds=dt,
            last=frames >= s.total_frames,
            sps=lengths.sum() / dt,
            last_return=last,
            iterations=max(gen, math.ceil(s.total_frames / max(1, frames / gen))),
        )
    env.close()
    return run.finish()
