"""The ``smile/…Joints-v0`` IDs, registered in PettingZoo's own registry with string entry points.

Importing :mod:`smile_marl` calls :func:`register_envs`; env modules are imported only when an
env is made. ``pettingzoo.make("parallel", "smile/HalfCheetahJoints-v0")`` then works, as does
``pettingzoo.make("aec", …)`` for the AEC form.
"""

from __future__ import annotations

from typing import Any

__all__ = ["ENV_MODULES", "make", "register_envs", "registered_ids"]

#: ID → the module (under smile_marl.envs) that defines ``parallel_env`` and ``env``.
ENV_MODULES: dict[str, str] = {
    "smile/SwimmerJoints-v0": "swimmer_joints_v0",
    "smile/HopperJoints-v0": "hopper_joints_v0",
    "smile/Walker2dJoints-v0": "walker2d_joints_v0",
    "smile/HalfCheetahJoints-v0": "half_cheetah_joints_v0",
    "smile/AntJoints-v0": "ant_joints_v0",
    "smile/HumanoidJoints-v0": "humanoid_joints_v0",
    "smile/ManySegmentSwimmerJoints-v0": "many_segment_swimmer_joints_v0",
    "smile/CustomJoints-v0": "custom_joints_v0",  # your own MJCF (xml_file=...)
}
MAX_CYCLES = 1000


def register_envs() -> None:
    """Register every ID in PettingZoo's registry (parallel and AEC forms); idempotent."""
    import pettingzoo

    for env_id, module in ENV_MODULES.items():
        target = f"smile_marl.envs.{module}"
        for env_type, attr in (("parallel", "parallel_env"), ("aec", "env")):
            registry = (
                pettingzoo.parallel_registry if env_type == "parallel" else pettingzoo.aec_registry
            )
            if env_id not in registry:
                pettingzoo.register(
                    env_type, env_id, entry_point=f"{target}:{attr}", max_cycles=MAX_CYCLES
                )


def registered_ids() -> list[str]:
    """The smile_marl env IDs, in the paper's order then the extras."""
    return list(ENV_MODULES)


def make(env_id: str, **kwargs: Any) -> Any:
    """Make the ParallelEnv registered as ``env_id``; kwargs go to its constructor.

    Raises:
        ValueError: ``env_id`` is not a registered smile_marl ID (the message lists them).
    """
    if env_id not in ENV_MODULES:
        raise ValueError(
            f"unknown env id {env_id!r}; registered smile_marl ids: {registered_ids()}"
        )
    import importlib

    module = importlib.import_module(f"smile_marl.envs.{ENV_MODULES[env_id]}")
    return module.parallel_env(**kwargs)
