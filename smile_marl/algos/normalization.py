"""Moved to :mod:`smile_marl.torchrl.normalization` (it drives the TorchRL env's fused step);
kept so that old imports work."""

from smile_marl.torchrl.normalization import NormalizedEnv, RunningNorm

__all__ = ["NormalizedEnv", "RunningNorm"]
