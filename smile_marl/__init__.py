"""smile_marl: decomposed deep RL for robot control (SMILE), one agent per MuJoCo joint.

Importing this package registers the ``smile/…Joints-v0`` IDs in PettingZoo's registry::

    import smile_marl, pettingzoo
    env = smile_marl.make("smile/HalfCheetahJoints-v0")          # a pettingzoo ParallelEnv
    env = pettingzoo.make("parallel", "smile/HalfCheetahJoints-v0")

The environment half needs only numpy, mujoco, gymnasium and pettingzoo; the TorchRL half
(``pip install "smile-marl[torchrl]"``) is imported lazily.
"""

from __future__ import annotations

from smile_marl.envs.registry import make, register_envs, registered_ids

__version__ = "0.1.0"
__all__ = ["__version__", "make", "registered_ids"]

register_envs()
