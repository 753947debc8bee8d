"""smile_marl: decomposed deep RL for robot control (SMILE), one agent per MuJoCo joint.

Importing this package registers the ``smile/…Joints-v0`` IDs in PettingZoo's registry::

    import smile_marl, pettingzoo
    env = smile_marl.make("smile/HalfCheetahJoints-v0")          # a pettingzoo ParallelEnv
    env = pettingzoo.make("parallel", "smile/HalfCheetahJoints-v0")

The environment half needs only numpy, mujoco, gymnasium and pettingzoo; the batched TorchRL env
(``pip install "smile-marl[torchrl]"``) and the trainer (``pip install "smile-marl[train]"``) are
imported lazily.
"""

from __future__ import annotations

from typing import Any

from smile_marl.envs.registry import make, register_envs, registered_ids
from smile_marl.version import __version__

__all__ = ["__version__", "make", "make_torchrl_env", "registered_ids"]


def make_torchrl_env(env_id: str, **kwargs: Any) -> Any:
    """``N`` robots of ``env_id`` as one TorchRL env (``num_envs=``, ``seed=``, ``device=``).

    Needs the ``torchrl`` extra; see :class:`smile_marl.torchrl.JointsTorchRLEnv`.
    """
    from smile_marl.torchrl.env import make_torchrl_env as _make

    return _make(env_id, **kwargs)


register_envs()
