"""TorchRL integration (needs the ``torchrl`` extra): the batched joint-agent env."""

from __future__ import annotations

from smile_marl.torchrl.env import JointsTorchRLEnv, make_torchrl_env, worker_env_makers

__all__ = ["JointsTorchRLEnv", "make_torchrl_env", "worker_env_makers"]
