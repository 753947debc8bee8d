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
  config group (``algo.random_search.*``), declared by its schema ``RandomSearchConfig``
  (defaults, bounds, did-you-mean); it trains in smile_marl's run skeleton
  (:class:`~smile_marl.algos.skeleton.RunSkeleton`: the run dir smile-train opened, its
  config, ``metrics.csv``, checkpoints with resume, ``evals.jsonl``, ``eval.json``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from smile_marl import coordination
from smile_marl.algos.episodes import batched_env, play_episodes, summary
from smile_marl.algos.evaluation import EVAL_SEED_OFFSET
from smile_marl.algos.rule_configs import RuleConfig
from smile_marl.algos.rules import LearningRule, register_rule
from smile_marl.algos.schema import setting
from smile_marl.algos.skeleton import NumpyGenerator, RunSkeleton, StateHooks, seed_run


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
    graph_kind = "static"  # learned, the same for every state
    metrics = ("doi/learned_static/sparsity_loss",)  # its own column of metrics.csv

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

    def metric_values(self) -> dict[str, float]:
        with torch.no_grad():  # the penalty at the end of the iteration's update
            return {"doi/learned_static/sparsity_loss": float(self.auxiliary_loss(None))}


coordination.register("learned_static", LearnedStatic)


# -- a learning rule ---------------------------------------------------------------------------
@dataclass(kw_only=True)
class RandomSearchSettings:
    """``algo.random_search``: ARS V2's settings, each with its default and bounds."""

    directions: int = setting(8, low=1, doc="perturbations per iteration, each played + and -")
    step_size: float = setting(0.02, low=0.0, open_low=True, doc="α")
    noise: float = setting(0.03, low=0.0, open_low=True, doc="ν")


@dataclass(kw_only=True)
class RandomSearchConfig(RuleConfig):
    """The rule's config group (stored as ``algo/schema/random_search``): its own keys under
    ``random_search``, and every rule's (``eval``, ``checkpoint_every``)."""

    loss: str = "random_search"
    checkpoint_every: int = setting(1, low=1, doc="iterations between checkpoints")
    random_search: RandomSearchSettings = field(default_factory=RandomSearchSettings)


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


class _Linear:
    """The policy's weights ``θ [A, S]`` (a checkpointed component: state_dict/load_state_dict)."""

    def __init__(self, A: int, S: int) -> None:
        self.theta = np.zeros((A, S))

    def state_dict(self) -> np.ndarray:
        return self.theta

    def load_state_dict(self, theta: np.ndarray) -> None:
        self.theta = theta


def run_random_search(opened: Any, s: Any, c: RandomSearchSettings) -> dict[str, Any]:
    seed_run(s)
    env = batched_env(s, 2 * c.directions, seed=s.seed)
    S, A = env.layout.state_dim, env.n_agents
    policy, norm = _Linear(A, S), _Norm(S)
    rng = np.random.default_rng(s.seed)

    # thetas [K, A, S] → act(states [K, S]) → actions [K, A]
    def act(thetas: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
        return lambda states: np.tanh(np.einsum("kas,ks->ka", thetas, norm(states)))

    def evaluate_theta(frames: int) -> dict[str, Any]:
        eval_env = batched_env(s, s.eval_episodes, seed=s.seed + EVAL_SEED_OFFSET)
        thetas = np.repeat(policy.theta[None], s.eval_episodes, 0)
        returns, _, _ = play_episodes(eval_env, act(thetas))
        eval_env.close()
        return summary(s, "random_search", returns, frames=frames)

    def set_norm(state: Any) -> None:
        norm.mean, norm.var, norm.count = state

    # the run dir's checkpoints, resume, evaluations, metrics.csv rows and eval.json
    run = RunSkeleton(
        opened,
        s,
        components={
            "theta": policy,
            "norm": StateHooks(lambda: (norm.mean, norm.var, norm.count), set_norm),
            "rng": NumpyGenerator(rng),
        },
        evaluate=evaluate_theta,
        metadata={"loss": "random_search"},
    )
    while run.frames < s.total_frames:
        t0 = time.perf_counter()
        theta = policy.theta
        delta = rng.standard_normal((c.directions, A, S))
        thetas = np.concatenate([theta + c.noise * delta, theta - c.noise * delta])
        env.seed(s.seed + 1 + run.iteration * 2 * c.directions)
        returns, lengths, seen = play_episodes(env, act(thetas))
        norm.update(seen)
        plus, minus = returns[: c.directions], returns[c.directions :]
        sigma = float(returns.std()) or 1.0
        step = np.einsum("k,kas->as", plus - minus, delta)
        update = c.step_size / (c.directions * sigma) * step
        policy.theta = theta + update
        frames = run.frames + int(lengths.sum())
        dt = time.perf_counter() - t0
        run.end_iteration(
            {"charts/episodic_return": float(returns.mean()),
             "charts/episodic_length": float(lengths.mean()),
             "charts/episodes": len(returns), "charts/SPS": lengths.sum() / dt,
             "time/collect": dt, "time/update": 0.0,
             "random_search/step_norm": float(np.linalg.norm(update))},
            frames=frames, seconds=dt, last=frames >= s.total_frames, sps=lengths.sum() / dt,
            last_return=float(returns.mean()),
            iterations=math.ceil(s.total_frames / max(1.0, frames / (run.iteration + 1))),
        )  # fmt: skip
    env.close()
    return run.finish()


def _prepare(cfg: Any, s: Any) -> Callable[[Any], dict[str, Any]]:
    # s.algo: the rule's group, checked against RandomSearchConfig before the run dir opens
    return lambda opened: run_random_search(opened, s, s.algo.random_search)


register_rule(
    LearningRule(
        "random_search",
        _prepare,
        views=("robot",),
        description="a linear policy for the whole robot",
        acting_policy=False,
        schema=RandomSearchConfig,
        metrics=("random_search/step_norm",),  # its own column of metrics.csv
    )
)
