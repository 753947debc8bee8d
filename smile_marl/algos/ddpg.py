"""DDPG, the paper's off-policy baseline, on the whole robot, with TorchRL's ``DDPGLoss``.

CleanRL's ``ddpg_continuous_action`` settings by default: 256×256 ReLU actor and critic, Adam
(lr 3e-4), a replay buffer of up to 1M transitions, batches of 256, γ from the env config, target
networks by Polyak averaging (τ = 0.005, TorchRL's ``SoftUpdate``), Gaussian exploration noise
(std 0.1), uniform random actions for the first ``learning_starts`` frames, and **one gradient
update per frame** (``num_envs`` robots step together and ``num_envs`` updates follow).

One difference from CleanRL: every update steps the critic, the actor and the target networks,
as in Lillicrap et al.'s DDPG. CleanRL's script steps the actor and the targets on every second
update only (``policy_frequency=2``, the delayed policy update TD3 introduced), and takes the
actor's gradient after the critic's step, where here both gradients read the same weights.

The run dir is ``smile-train``'s: resolved config, ``metrics.csv`` (one row per ``log_every``
frames), atomic checkpoints (networks, optimisers, the replay buffer, RNGs: resume continues the
run), ``eval.json`` from the deterministic actor, the learning curve. Configured by
``algo=ddpg`` (``configs/algo/ddpg.yaml``) with ``env.view=robot doi=none``.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from smile_marl.algos.rule_configs import DDPGSettings

__all__ = ["DDPGLearner", "run_ddpg"]


def _mlp(in_dim: int, out_dim: int, hidden: tuple[int, ...]) -> Any:
    from torch import nn

    layers: list[nn.Module] = []
    for h in hidden:
        layers += [nn.Linear(in_dim, h), nn.ReLU()]
        in_dim = h
    layers.append(nn.Linear(in_dim, out_dim))
    return nn.Sequential(*layers)


class DDPGLearner:
    """DDPG's networks, TorchRL ``DDPGLoss``, optimisers and target updates: one update per call.

    ``actor`` maps ``[..., S]`` robot states to ``[..., A]`` controls in ``[low, high]`` (a tanh
    squashed MLP); the critic maps ``(state, action)`` to ``[..., 1]``. ``update(batch)`` takes a
    TensorDict of ``batch_size`` transitions with keys ``observation [B, S]``, ``action [B, A]``,
    ``("next", "observation") [B, S]``, ``("next", "reward") [B, 1]``, ``("next", "terminated")``
    and ``("next", "done")`` (``[B, 1]`` bool; the TD(0) target bootstraps unless done) and makes
    one critic step, one actor step (both gradients from the weights before either step) and one
    Polyak update of the target networks; it returns ``(actor loss, value loss)`` as floats.
    Networks are made in that order (actor, critic), so the global torch seed fixes them.
    """

    def __init__(
        self, S: int, A: int, low: Any, high: Any, d: DDPGSettings, *, gamma: float
    ) -> None:
        import torch
        from tensordict.nn import TensorDictModule
        from torch import nn
        from torchrl.objectives import DDPGLoss, SoftUpdate, ValueEstimators

        scale, bias = (high - low) / 2, (high + low) / 2

        class Actor(nn.Module):
            def __init__(self) -> None:
                super().__init__()
                self.net = _mlp(S, A, d.hidden)

            def forward(self, obs: torch.Tensor) -> torch.Tensor:
                return torch.tanh(self.net(obs)) * scale + bias

        class Critic(nn.Module):
            def __init__(self) -> None:
                super().__init__()
                self.net = _mlp(S + A, 1, d.hidden)

            def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
                return self.net(torch.cat([obs, action], -1))

        self.actor, self.critic = Actor(), Critic()
        actor = TensorDictModule(self.actor, in_keys=["observation"], out_keys=["action"])
        critic = TensorDictModule(
            self.critic, in_keys=["observation", "action"], out_keys=["state_action_value"]
        )
        self.loss = DDPGLoss(actor, critic, delay_actor=True, delay_value=True, loss_function="l2")
        self.loss.make_value_estimator(ValueEstimators.TD0, gamma=gamma)
        self.target = SoftUpdate(self.loss, tau=d.polyak_tau)
        # fused: one kernel per step instead of per-tensor ops (the same update rule)
        actor_params = list(self.loss.actor_network_params.values(True, True))
        critic_params = list(self.loss.value_network_params.values(True, True))
        self.actor_optim = torch.optim.Adam(actor_params, lr=d.actor_lr, fused=True)
        self.critic_optim = torch.optim.Adam(critic_params, lr=d.critic_lr, fused=True)

    def update(self, batch: Any) -> tuple[float, float]:
        out = self.loss(batch)
        self.critic_optim.zero_grad()
        self.actor_optim.zero_grad()
        out["loss_value"].backward()
        out["loss_actor"].backward()  # before any step: both graphs read the weights
        self.critic_optim.step()
        self.actor_optim.step()
        self.target.step()
        return float(out["loss_actor"].detach()), float(out["loss_value"].detach())


class _Buffer:
    """A preallocated ring buffer of transitions (torch tensors), sampled uniformly."""

    def __init__(self, capacity: int, S: int, A: int) -> None:
        import torch

        self.obs = torch.zeros(capacity, S)
        self.action = torch.zeros(capacity, A)
        self.reward = torch.zeros(capacity, 1)
        self.next_obs = torch.zeros(capacity, S)
        self.terminated = torch.zeros(capacity, 1, dtype=torch.bool)
        self.capacity, self.size, self.pos = capacity, 0, 0

    def add(self, obs: Any, action: Any, reward: Any, next_obs: Any, terminated: Any) -> None:
        import torch

        n = obs.shape[0]
        idx = (torch.arange(n) + self.pos) % self.capacity
        self.obs[idx], self.action[idx], self.next_obs[idx] = obs, action, next_obs
        self.reward[idx, 0], self.terminated[idx, 0] = reward, terminated
        self.pos = (self.pos + n) % self.capacity
        self.size = min(self.capacity, self.size + n)

    def sample(self, batch: int, generator: Any) -> Any:
        import torch
        from tensordict import TensorDict

        i = torch.randint(self.size, (batch,), generator=generator)
        term = self.terminated[i]
        return TensorDict(
            {
                "observation": self.obs[i],
                "action": self.action[i],
                ("next", "observation"): self.next_obs[i],
                ("next", "reward"): self.reward[i],
                ("next", "terminated"): term,
                ("next", "done"): term,  # truncation bootstraps: only termination ends the value
            },
            batch_size=[batch],
        )

    def state_dict(self) -> dict[str, Any]:
        n = self.size
        return {
            "obs": self.obs[:n].clone(),
            "action": self.action[:n].clone(),
            "reward": self.reward[:n].clone(),
            "next_obs": self.next_obs[:n].clone(),
            "terminated": self.terminated[:n].clone(),
            "size": n,
            "pos": self.pos,
        }

    def load_state_dict(self, st: dict[str, Any]) -> None:
        n = st["size"]
        self.obs[:n], self.action[:n], self.reward[:n] = st["obs"], st["action"], st["reward"]
        self.next_obs[:n], self.terminated[:n] = st["next_obs"], st["terminated"]
        self.size, self.pos = n, st["pos"]


def run_ddpg(opened: Any, s: Any, d: DDPGSettings) -> dict[str, Any]:
    """Train with DDPG (``algo.loss=ddpg``) in the run dir ``opened`` (``smile-train``'s)."""
    import torch

    from smile_marl.algos.episodes import batched_env, play_episodes, summary
    from smile_marl.algos.evaluation import EVAL_SEED_OFFSET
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
    S, A = env.layout.state_dim, env.n_agents
    low, high = torch.as_tensor(env.ctrl_low).float(), torch.as_tensor(env.ctrl_high).float()
    scale = (high - low) / 2  # exploration noise is relative to the control range
    learner = DDPGLearner(S, A, low, high, d, gamma=s.gamma)
    actor_net = learner.actor
    buffer = _Buffer(min(d.buffer_size, s.total_frames), S, A)
    gen = torch.Generator().manual_seed(s.seed + 1)
    rng = np.random.default_rng(s.seed)
    env.reset()

    def evaluate_actor(frames: int) -> dict[str, Any]:
        """The deterministic actor's returns on the held-out evaluation seeds."""
        eval_env = batched_env(s, s.eval_episodes, seed=s.seed + EVAL_SEED_OFFSET)

        def act(state: np.ndarray) -> np.ndarray:
            with torch.no_grad():
                return actor_net(torch.as_tensor(state, dtype=torch.float32)).numpy()

        rets, _, _ = play_episodes(eval_env, act)
        eval_env.close()
        return summary(s, "ddpg", rets, frames=frames)

    run = RunSkeleton(
        opened,
        s,
        components={
            "loss": learner.loss,
            "actor_optim": learner.actor_optim,
            "critic_optim": learner.critic_optim,
            "buffer": buffer,
            "engine": StateHooks(env.get_state, env.set_state),
            "torch_gen": TorchGenerator(gen),
            "numpy_rng": NumpyGenerator(rng),
            "torch_rng": TorchRNG(),
        },
        evaluate=evaluate_actor,
        metadata={"loss_name": "ddpg"},
    )
    ended_returns: list[float] = []
    ended_lengths: list[int] = []
    losses: dict[str, list[float]] = {"actor": [], "value": []}
    t_row, update_s = time.perf_counter(), 0.0
    frames = frames_row = run.frames
    last = None
    while frames < s.total_frames:
        obs = torch.as_tensor(env.state(), dtype=torch.float32)
        if frames < d.learning_starts:
            action = torch.as_tensor(rng.uniform(env.ctrl_low, env.ctrl_high, (d.num_envs, A)))
            action = action.float()
        else:
            with torch.no_grad():
                action = actor_net(obs)
            noise = torch.as_tensor(rng.standard_normal((d.num_envs, A)), dtype=torch.float32)
            action = torch.clamp(action + noise * d.exploration_noise * scale, low, high)
        step = env.step(action.numpy().astype(np.float64))
        next_obs = torch.as_tensor(step.state, dtype=torch.float32)
        buffer.add(
            obs,
            action,
            torch.as_tensor(step.reward).float(),
            next_obs,
            torch.as_tensor(step.terminated),
        )
        ended = step.terminated | step.truncated
        for k in np.flatnonzero(ended):
            ended_returns.append(float(step.episode_return[k]))
            ended_lengths.append(int(step.episode_length[k]))
        if ended.any():
            env.reset(ended)
        frames += d.num_envs
        if frames >= d.learning_starts and buffer.size >= d.batch_size:
            t_update = time.perf_counter()
            for _ in range(d.num_envs):  # one update per frame
                actor_loss, value_loss = learner.update(buffer.sample(d.batch_size, gen))
                losses["actor"].append(actor_loss)
                losses["value"].append(value_loss)
            update_s += time.perf_counter() - t_update
        if frames - frames_row >= d.log_every or frames >= s.total_frames:
            dt = time.perf_counter() - t_row
            if ended_returns:
                last = float(np.mean(ended_returns))
            run.end_iteration(
                {
                    "charts/episodic_return": float(np.mean(ended_returns))
                    if ended_returns
                    else None,
                    "charts/episodic_length": float(np.mean(ended_lengths))
                    if ended_lengths
                    else None,
                    "charts/episodes": len(ended_returns),
                    "charts/SPS": (frames - frames_row) / dt,
                    "charts/learning_rate": d.actor_lr,
                    "losses/policy_loss": float(np.mean(losses["actor"]))
                    if losses["actor"]
                    else None,
                    "losses/value_loss": float(np.mean(losses["value"]))
                    if losses["value"]
                    else None,
                    # seconds per gradient update (a sampled batch and one step of both nets),
                    # and the row's seconds outside the updates (stepping, acting, the buffer)
                    "time/update": update_s / len(losses["value"]) if losses["value"] else None,
                    "time/collect": dt - update_s,
                },
                frames=frames,
                seconds=dt,
                last=frames >= s.total_frames,
                sps=(frames - frames_row) / dt,
                last_return=last,
                iterations=math.ceil(s.total_frames / d.log_every),
            )
            ended_returns, ended_lengths = [], []
            losses = {"actor": [], "value": []}
            update_s = 0.0
            t_row, frames_row = time.perf_counter(), frames
    env.close()
    return run.finish()
