"""Helpers for the env tests: paired Gymnasium/smile_marl rollouts."""

from __future__ import annotations

from typing import Any

import numpy as np

PAPER_IDS = {
    "smile/SwimmerJoints-v0": "Swimmer-v5",
    "smile/HopperJoints-v0": "Hopper-v5",
    "smile/Walker2dJoints-v0": "Walker2d-v5",
    "smile/HalfCheetahJoints-v0": "HalfCheetah-v5",
}
EXTRA_GYM_IDS = {
    "smile/AntJoints-v0": "Ant-v5",
    "smile/HumanoidJoints-v0": "Humanoid-v5",
}


def split(env: Any, action: np.ndarray) -> dict[str, np.ndarray]:
    """A whole-robot action → the per-agent dict (views of shape (1,))."""
    return {a: action[i : i + 1] for i, a in enumerate(env.possible_agents)}


def random_actions(rng: np.random.Generator, low: np.ndarray, high: np.ndarray, scale: float):
    mid, half = (high + low) / 2, (high - low) / 2
    return (mid + scale * half * rng.uniform(-1, 1, size=low.shape)).astype(np.float32)
