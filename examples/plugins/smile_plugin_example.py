"""A smile_marl plugin: a DoI method with its own auxiliary loss and a new learning rule,
trained through ``smile-train`` with no file of smile_marl edited (docs/training.md, "Plugins").

    smile-train plugins=[examples/plugins/smile_plugin_example.py] \\
        hydra.searchpath=[file://$PWD/examples/plugins/configs] doi=learned_static env=hopper
    smile-train plugins=[examples/plugins/smile_plugin_example.py] \\
        hydra.searchpath=[file://$PWD/examples/plugins/configs] algo=random_search \\
        env=hopper env.view=robot doi=none

* ``learned_static`` (DoI): one learned weight matrix ``W = softmax(logits)`` for every state,
  trained by the policy gradient, with an auxiliary loss ``sparsity · H(W)`` (the mean row
  entropy) that pushes each joint to attend to few others. It uses two training hooks of
  :class:`~smile_marl.coordination.CoordinationModule`: ``auxiliary_loss`` and ``graph_kind``.
* ``random_search`` (learning rule): basic random search (Mania et al. 2018, ARS V2: a linear
  policy on running-normalised states), whole robot, in the batched simulator: ``directions``
  perturbations ``δ_k``, one episode each of ``θ ± ν·δ_k``, and
  ``θ ← θ + α / (directions · σ_R) · Σ_k (R⁺_k − R⁻_k) δ_k``. Its settings come from its own
  config group (``algo.random_search.*``), its run dir is the one smile-train opened (config,
  ``metrics.csv``, checkpoints with resume, ``evals.jsonl``, ``eval.json``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from smile_marl import coordination
from smile_marl.algos import logging as metric_log
from smile_marl.algos.checkpoint import save_checkpoint
from smile_marl.algos.config import get_int, get_setting
from smile_marl.algos.episodes import batched_env, finish_run, play_episodes, summary
from smile_marl.algos.evaluation import EVAL_SEED_OFFSET
from smile_marl.algos.rules import LearningRule, register_rule


# -- a DoI method with an auxiliary loss ---------------------------------------------------------
@dataclass(kw_only=True)
class LearnedStaticConfig(coordination.CoordinationConfig):
    """``learned_static``: ``sparsity`` weighs the mean row entropy added to the policy loss."""

    sparsity: float = 0.01

    def __post_init__(self) -> None:
        super().__post_init__()
        if not isinstance(self.sparsity, (int, float)) or self.sparsity < 0:
            raise ValueError(f"sparsity must be a number >= 0, got {self.sparsity!r}")


class LearnedStatic(coordination.CoordinationModule):
    config_cls = LearnedStaticConfig
    graph_kind = "learned"

    def __init__(self, config: LearnedStaticConfig) -> None:
        super().__init__(config)
        self.logits = torch.nn.Parameter(torch.zeros(self.n_agents, self.n_agents))

    @property
    def enhanced_dim(self) -> int:
        return self.n_agents * self.local_dim + self.global_dim

    def weights(self) -> torch.Tensor:
        return torch.softmax(self.logits, dim=-1)

    def coordinate(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        s, g = self.split(obs)
        w = self.weights().to(obs.dtype)
        doi = w.expand(*obs.shape[:-2], self.n_agents, self.n_agents)
        return self.weighted_states(s, g, w), doi

    def auxiliary_loss(self, td: Any) -> torch.Tensor:
        w = self.weights()
        entropy = -(w * torch.log(w.clamp_min(1e-12))).sum(-1).mean()
        return self.config.sparsity * entropy


coordination.register("learned_static", LearnedStatic)


# -- a learning rule ---------------------------------------------------------------------------
@dataclass(frozen=True)
class RandomSearchSettings:
    directions: int
    step_size: float
    noise: float


def random_search_settings(cfg: Any) -> RandomSearchSettings:
    def num(key: str) -> float:
        v = get_setting(cfg, f"algo.random_search.{key}")
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not v > 0:
            raise ValueError(f"config algo.random_search.{key}: expected a number > 0, got {v!r}")
        return float(v)

    return RandomSearchSettings(
        directions=get_int(cfg, "algo.random_search.directions", minimum=1),
        step_size=num("step_size"),
        noise=num("noise"),
    )


class _Norm:
    """Running mean and variance of the states seen (ARS V2)."""

    def __init__(self, dim: int) -> None:
        self.mean, self.var, self.count = np.zeros(dim), np.ones(dim), 1e-4

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return (x - self.mean) / np.sqrt(self.var + 1e-8)

    def update(self, batch: np.ndarray) -> None:
        n, mean, var = len(batch), batch.mean(0), batch.var(0)
        delta, total = mean - self.mean, self.count + n
        self.mean = self.mean + delta * n / total
        self.var = (self.var * self.count + var * n + delta**2 * self.count * n / total) / total
        self.count = total


def run_random_search(opened: Any, s: Any, c: RandomSearchSettings) -> dict[str, Any]:
    run_dir = opened.run_dir
    env = batched_env(s, 2 * c.directions, seed=s.seed)
    S, A = env.layout.state_dim, env.n_agents
    theta, norm = np.zeros((A, S)), _Norm(S)
    rng = np.random.default_rng(s.seed)
    it, frames, elapsed = 0, 0, 0.0
    ck = opened.checkpoint
    if ck is not None:
        theta, it, frames, elapsed = ck["theta"], ck["iteration"], ck["frames"], ck["elapsed"]
        norm.mean, norm.var, norm.count = ck["norm"]
        rng.bit_generator.state = ck["rng"]
    evals = metric_log.EvalLog(run_dir, s.eval_every, resume_from=it if ck else None)

    def act(thetas: np.ndarray):  # [K, A, S] → act(states [K, S]) → actions [K, A]
        return lambda states: np.tanh(np.einsum("kas,ks->ka", thetas, norm(states)))

    def evaluate_theta() -> dict[str, Any]:
        eval_env = batched_env(s, s.eval_episodes, seed=s.seed + EVAL_SEED_OFFSET)
        returns, _, _ = play_episodes(eval_env, act(np.repeat(theta[None], s.eval_episodes, 0)))
        eval_env.close()
        return summary(s, "random_search", returns, frames=frames)

    def checkpoint() -> None:
        save_checkpoint(
            {"iteration": it, "frames": frames, "elapsed": elapsed, "theta": theta,
             "norm": (norm.mean, norm.var, norm.count), "rng": rng.bit_generator.state,
             "env_id": s.env_id, "method": s.method, "loss": "random_search",
             "config": opened.resolved},
            opened.checkpoint_path,
        )  # fmt: skip

    if ck is None:
        checkpoint()
    logger = opened.open_logger(s, resume_from=it if ck is not None else None)
    while frames < s.total_frames:
        t0 = time.perf_counter()
        delta = rng.standard_normal((c.directions, A, S))
        thetas = np.concatenate([theta + c.noise * delta, theta - c.noise * delta])
        env.seed(s.seed + 1 + it * 2 * c.directions)
        returns, lengths, seen = play_episodes(env, act(thetas))
        norm.update(seen)
        plus, minus = returns[: c.directions], returns[c.directions :]
        sigma = float(returns.std()) or 1.0
        step = np.einsum("k,kas->as", plus - minus, delta)
        theta = theta + c.step_size / (c.directions * sigma) * step
        it += 1
        before, frames = frames, frames + int(lengths.sum())
        dt = time.perf_counter() - t0
        elapsed += dt
        eval_mean = None
        if evals.due(before, frames, last=frames >= s.total_frames):
            result = evaluate_theta()
            evals.record(it, frames, result, final=frames >= s.total_frames)
            eval_mean = result["mean"]
        logger.log(
            {"iteration": it, "frames": frames, "time": round(elapsed, 3),
             "charts/episodic_return": float(returns.mean()),
             "charts/episodic_length": float(lengths.mean()),
             "charts/episodes": len(returns), "charts/SPS": lengths.sum() / dt,
             "eval/return_mean": eval_mean, "time/collect": dt, "time/update": 0.0}
        )  # fmt: skip
        if it % s.checkpoint_every == 0 or frames >= s.total_frames:
            checkpoint()
    env.close()
    result = evals.final(frames, evaluate_theta)
    return finish_run(run_dir, result, logger, evals, iteration=it)


def _prepare(cfg: Any, s: Any):
    c = random_search_settings(cfg)  # its own config group, checked before the run dir opens
    if not math.isfinite(c.step_size):
        raise ValueError("config algo.random_search.step_size: expected a finite number")
    return lambda opened: run_random_search(opened, s, c)


register_rule(
    LearningRule(
        "random_search",
        _prepare,
        views=("robot",),
        description="a linear policy for the whole robot",
        acting_policy=False,
    )
)
