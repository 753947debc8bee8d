"""The training env and the PPO modules of a :class:`~smile_marl.algos.config.TrainSettings`.

``smile-train`` builds them here, and so do the benchmarks and tests that need what it trains
with (one place, so that they cannot drift apart)::

    from smile_marl.algos.build import build_modules, make_training_env
    env = make_training_env(s)               # the batched env, normalised as configured
    mods = build_modules(s, env)             # coordination module, policy, critic, loss
"""

from __future__ import annotations

from typing import Any

from smile_marl.algos.settings import TrainSettings

__all__ = ["base_env", "build_modules", "make_batched_env", "make_training_env"]


def make_batched_env(
    s: TrainSettings, *, num_envs: int | None = None, seed: int | None = None
) -> Any:
    """The batched TorchRL env of ``s``: its robot, view, episode length and env arguments;
    ``num_envs`` and ``seed`` default to ``s``'s."""
    import smile_marl

    return smile_marl.make_torchrl_env(
        s.env_id,
        num_envs=s.num_envs if num_envs is None else num_envs,
        seed=s.seed if seed is None else seed,
        max_cycles=s.max_cycles,
        view=s.view,
        nthread=s.threads,
        **s.env_kwargs,
    )


def make_training_env(
    s: TrainSettings, *, num_envs: int | None = None, seed: int | None = None
) -> Any:
    """:func:`make_batched_env` inside a
    :class:`~smile_marl.torchrl.normalization.NormalizedEnv` when ``s.normalize_observations``
    (fresh running statistics of ``(group, "observation")`` and ``"state"``)."""
    from smile_marl.torchrl.normalization import NormalizedEnv

    base = make_batched_env(s, num_envs=num_envs, seed=seed)
    if not s.normalize_observations:
        return base
    return NormalizedEnv(base, observation_norm(base))


def observation_norm(base: Any) -> Any:
    """Fresh running statistics of ``(group, "observation")`` and ``"state"`` for the batched env
    ``base`` (the trainer's, and the one :func:`~smile_marl.algos.trained.load_trained` fills
    from a checkpoint)."""
    from smile_marl.torchrl.normalization import RunningNorm

    shapes = [(base.n_group_agents, base.agent_obs_dim), (base.layout.state_dim,)]
    return RunningNorm([(base.group, "observation"), "state"], shapes)


def base_env(env: Any) -> Any:
    """The batched env inside ``env`` (itself when it is not a ``TransformedEnv``)."""
    from torchrl.envs import TransformedEnv

    return env.base_env if isinstance(env, TransformedEnv) else env


def build_modules(s: TrainSettings, env: Any) -> Any:
    """The :class:`~smile_marl.algos.ppo.PPOModules` of ``s`` for ``env`` (a batched env from
    :func:`make_training_env`, or one of its kind): agents, widths and group read off the env."""
    import torch

    from smile_marl.algos.ppo import build_ppo

    base = base_env(env)
    joints = s.view == "joints"
    return build_ppo(
        n_agents=base.n_group_agents,
        local_dim=base.layout.local_dim if joints else base.agent_obs_dim,
        global_dim=base.layout.global_dim if joints else 0,
        state_dim=base.layout.state_dim,
        action_dim=base.agent_action_dim,
        adjacency=torch.as_tensor(base.agent_adjacency),
        s=s,
        group=base.group,
        action_pad_mask=torch.as_tensor(base.layout.action_pad_mask) if joints else None,
    )
