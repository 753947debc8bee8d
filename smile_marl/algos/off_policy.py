"""The off-policy loop every replay-based rule trains in: DDPG, TD3, SAC and their per-joint
twins MATD3 and MASAC.

One loop, CleanRL's ``*_continuous_action`` scripts' order of events, each frame:

1. act: before ``learning_starts`` frames uniform random controls (numpy, the run's
   ``Generator``); after, the learner's exploring action (:meth:`OffPolicyLearner.explore`);
2. step the ``num_envs`` robots of the batched simulator and store the transitions, the robot's
   state before and after, in TorchRL's replay buffer (:class:`~smile_marl.algos.replay.Replay`;
   ``("next", "done")`` is the termination only: a truncated episode bootstraps);
3. once ``learning_starts`` frames are collected, ``num_envs × updates_per_frame`` updates,
   each on a batch sampled uniformly (:meth:`OffPolicyLearner.update`).

Every ``log_every`` frames a ``metrics.csv`` row (returns of the episodes ended, SPS, the
losses averaged over the row's updates, seconds per update), checkpoints every
``checkpoint_every`` rows, evaluations of the deterministic policy
(:meth:`OffPolicyLearner.act`) on the held-out evaluation seeds: all by the
:class:`~smile_marl.algos.skeleton.RunSkeleton`. The checkpoint holds the learner's components,
the buffer's index (its rows are chunks in ``<run_dir>/replay/``), the simulator's state and the
three RNGs, so a killed run resumes bit for bit.

The buffer holds robot states, whatever the learner: a per-joint learner builds each joint's
observation from them when it updates (with the coordination graph of that moment, not the one
of the moment the transition was collected).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

__all__ = [
    "GaussianExploration",
    "OffPolicyLearner",
    "action_bounds",
    "robot_bounds",
    "run_off_policy",
]


class GaussianExploration:
    """``act`` and ``explore`` of a deterministic whole-robot actor (DDPG's, TD3's): set
    ``actor`` (``[N, S] → [N, A]``), ``low``, ``high``, ``scale`` (half the range) and
    ``noise_std`` (× ``scale``)."""

    actor: Any
    low: Any
    high: Any
    scale: Any
    noise_std: float

    def act(self, state: Any) -> Any:
        """The deterministic controls ``[N, A]`` for robot states ``[N, S]``."""
        return self.actor(state)

    def explore(self, state: Any, noise: Callable[[tuple[int, ...]], np.ndarray]) -> Any:
        """The actor's controls plus Gaussian noise (``noise_std`` × half the control range),
        clipped to the range."""
        import torch

        action = self.actor(state)
        eps = torch.as_tensor(noise(tuple(action.shape)), dtype=torch.float32)
        return torch.clamp(action + eps * self.noise_std * self.scale, self.low, self.high)


def robot_bounds(env: Any) -> tuple[Any, Any]:
    """The robot's control ranges as float32 tensors ``[nu]`` (the whole-robot rules')."""
    import torch

    return torch.as_tensor(env.ctrl_low).float(), torch.as_tensor(env.ctrl_high).float()


def action_bounds(env: Any) -> tuple[np.ndarray, np.ndarray]:
    """The flat action's bounds ``[nu]`` (the robot's controls), or with a partition
    ``[n·A]`` (each agent's entries; padding, which no actuator reads, 0): what the batched env
    steps with and the uniform random actions before ``learning_starts`` are drawn in."""
    p = env.partition
    if p is None:
        return env.ctrl_low, env.ctrl_high
    low = np.where(p.pad_mask, 0.0, p.ctrl_low).reshape(-1)
    return low, np.where(p.pad_mask, 0.0, p.ctrl_high).reshape(-1)


class OffPolicyLearner(Protocol):
    """What :func:`run_off_policy` trains (``S``: the robot's state size, ``A``: its controls).

    ``explore(state [N, S], noise)`` → the controls ``[N, A]`` to play while training
    (``noise(shape)``: standard normal draws from the run's numpy Generator, for the rules
    that explore by Gaussian noise); ``act(state [N, S])`` → the deterministic controls;
    ``update(batch)`` → one gradient update on a replayed batch, its losses by metric name
    (``losses/policy_loss`` and ``losses/value_loss``, and the rule's own); ``components``: the
    learner's state by name (networks, optimisers, counters), checkpointed. A learner with a
    ``bind_replay(replay)`` method is given the run's buffer before training (the per-joint
    rules read its latest rows for PODT's graph). Controls are flat ``[N, nu]`` (with a
    partition ``[N, n·A]``: :func:`action_bounds`).
    """

    components: dict[str, Any]
    learning_rate: float

    def explore(self, state: Any, noise: Callable[[tuple[int, ...]], np.ndarray]) -> Any: ...

    def act(self, state: Any) -> Any: ...

    def update(self, batch: Any) -> dict[str, float]: ...


def run_off_policy(
    opened: Any,
    s: Any,
    d: Any,
    make_learner: Callable[[Any], OffPolicyLearner],
    *,
    name: str,
) -> dict[str, Any]:
    """Train ``make_learner(env)`` (``env``: the run's batched simulator) in the run dir
    ``opened`` with the off-policy settings ``d`` (an
    :class:`~smile_marl.algos.rule_configs.OffPolicySettings`)."""
    import torch
    from tensordict import TensorDict

    from smile_marl.algos.episodes import batched_env, play_episodes, summary
    from smile_marl.algos.evaluation import EVAL_SEED_OFFSET
    from smile_marl.algos.replay import Replay
    from smile_marl.algos.skeleton import (
        NumpyGenerator,
        RunSkeleton,
        StateHooks,
        TorchGenerator,
        TorchRNG,
        seed_run,
    )

    seed_run(s)
    env = batched_env(s, d.num_envs, seed=s.seed)
    N = d.num_envs
    low, high = action_bounds(env)
    learner = make_learner(env)
    gen = torch.Generator().manual_seed(s.seed + 1)
    buffer = Replay(
        min(d.buffer_size, s.total_frames),
        batch_size=d.batch_size,
        generator=gen,
        run_dir=opened.run_dir,
        guard=opened.lock.check,
    )
    bind = getattr(learner, "bind_replay", None)
    if bind is not None:  # a learner that reads the latest transitions (PODT's graph)
        bind(buffer)
    rng = np.random.default_rng(s.seed)
    env.reset()

    def noise(shape: tuple[int, ...]) -> np.ndarray:
        return rng.standard_normal(shape)

    def evaluate(frames: int) -> dict[str, Any]:
        """The deterministic policy's returns on the held-out evaluation seeds."""
        eval_env = batched_env(s, s.eval_episodes, seed=s.seed + EVAL_SEED_OFFSET)

        def act(state: np.ndarray) -> np.ndarray:
            with torch.no_grad():
                return learner.act(torch.as_tensor(state, dtype=torch.float32)).numpy()

        rets, _, _ = play_episodes(eval_env, act)
        eval_env.close()
        return summary(s, name, rets, frames=frames)

    run = RunSkeleton(
        opened,
        s,
        components={
            **learner.components,
            "buffer": buffer,
            "engine": StateHooks(env.get_state, env.set_state),
            "torch_gen": TorchGenerator(gen),
            "numpy_rng": NumpyGenerator(rng),
            "torch_rng": TorchRNG(),
        },
        evaluate=evaluate,
        metadata={"loss_name": name},
    )
    ended_returns: list[float] = []
    ended_lengths: list[int] = []
    losses: dict[str, list[float]] = {}
    t_row, update_s, updates = time.perf_counter(), 0.0, 0
    frames = frames_row = run.frames
    last = None
    while frames < s.total_frames:
        obs = torch.as_tensor(env.state(), dtype=torch.float32)
        if frames < d.learning_starts:
            action = torch.as_tensor(rng.uniform(low, high, (N, len(low)))).float()
        else:
            with torch.no_grad():
                action = learner.explore(obs, noise)
        step = env.step(action.numpy().astype(np.float64))
        term = torch.as_tensor(step.terminated).unsqueeze(-1)
        buffer.extend(
            TensorDict(
                {
                    "observation": obs,
                    "action": action,
                    ("next", "observation"): torch.as_tensor(step.state, dtype=torch.float32),
                    ("next", "reward"): torch.as_tensor(step.reward).float().unsqueeze(-1),
                    ("next", "terminated"): term,
                    ("next", "done"): term,  # a truncation bootstraps: only termination ends it
                },
                batch_size=[N],
            )
        )
        ended = step.terminated | step.truncated
        for k in np.flatnonzero(ended):
            ended_returns.append(float(step.episode_return[k]))
            ended_lengths.append(int(step.episode_length[k]))
        if ended.any():
            env.reset(ended)
        frames += N
        if frames >= d.learning_starts and len(buffer) >= d.batch_size:
            t_update = time.perf_counter()
            for _ in range(N * d.updates_per_frame):
                for key, value in learner.update(buffer.sample()).items():
                    losses.setdefault(key, []).append(value)
                updates += 1
            update_s += time.perf_counter() - t_update
        if frames - frames_row >= d.log_every or frames >= s.total_frames:
            dt = time.perf_counter() - t_row
            if ended_returns:
                last = float(np.mean(ended_returns))
            row = {
                "charts/episodic_return": float(np.mean(ended_returns)) if ended_returns else None,
                "charts/episodic_length": float(np.mean(ended_lengths)) if ended_lengths else None,
                "charts/episodes": len(ended_returns),
                "charts/SPS": (frames - frames_row) / dt,
                "charts/learning_rate": learner.learning_rate,
                "losses/policy_loss": None,
                "losses/value_loss": None,
                **{key: float(np.mean(values)) for key, values in losses.items()},
                # seconds per gradient update (a sampled batch and one step of the nets), and
                # the row's seconds outside the updates (stepping, acting, the buffer)
                "time/update": update_s / updates if updates else None,
                "time/collect": dt - update_s,
            }
            run.end_iteration(
                row,
                frames=frames,
                seconds=dt,
                last=frames >= s.total_frames,
                sps=(frames - frames_row) / dt,
                last_return=last,
                iterations=math.ceil(s.total_frames / d.log_every),
            )
            ended_returns, ended_lengths, losses = [], [], {}
            update_s, updates = 0.0, 0
            t_row, frames_row = time.perf_counter(), frames
    env.close()
    return run.finish()
