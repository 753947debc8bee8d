"""Joint-agent MuJoCo environments (numpy, mujoco, gymnasium and pettingzoo only).

* :class:`~smile_marl.envs.joints_env.JointsEnv`: the PettingZoo ParallelEnv base class.
* :class:`~smile_marl.envs.decomposition.Decomposition`: agents, joints and kinematic adjacency of
  any MuJoCo model; :class:`~smile_marl.envs.decomposition.ObservationLayout`: where ``s_i`` and
  ``s_g`` sit in each agent's observation.
* One versioned module per registered robot (``half_cheetah_joints_v0`` …), whose docstring is
  the env's specification.
"""

from __future__ import annotations

from smile_marl.envs.decomposition import Decomposition, ObservationLayout
from smile_marl.envs.joints_env import JointsEnv
from smile_marl.envs.registry import ENV_MODULES, make, registered_ids

__all__ = [
    "ENV_MODULES",
    "Decomposition",
    "JointsEnv",
    "ObservationLayout",
    "make",
    "registered_ids",
]
