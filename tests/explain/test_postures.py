"""Posture labels follow the contact data and the torso's vertical velocity."""

from __future__ import annotations

import numpy as np
import pytest

from smile_marl.explain.postures import segment, segments
from smile_marl.explain.trace import Trace


def _trace(ground_rows: list[list[int]], vz: list[float], episode: list[int] | None = None):
    T = len(ground_rows)
    ground = np.array(ground_rows, dtype=bool)
    nb = ground.shape[1]
    root_vel = np.zeros((T, 3))
    root_vel[:, 2] = vz
    z = np.zeros((T, 2, 2))
    return Trace(
        env_id="test",
        agents=["joint_0", "joint_1"],
        joint_names=["a", "b"],
        body_names=[f"b{i}" for i in range(nb)],
        doi=z,
        joint_pos=np.zeros((T, 2, 3)),
        body_pos=np.zeros((T, nb, 3)),
        ground=ground,
        root_vel=root_vel,
        physics=np.zeros((T, 1)),
        episode=np.array(episode if episode is not None else [0] * T),
        step=np.arange(T),
        reward=np.zeros(T),
        dt=0.05,
    )


# bodies: world, root (torso), foot
STANCE, AIR, TORSO = [0, 0, 1], [0, 0, 0], [0, 1, 1]


def test_rules_on_a_synthetic_jump() -> None:
    rows = [STANCE, STANCE, AIR, AIR, AIR, STANCE, STANCE, STANCE, STANCE, TORSO]
    vz = [0, 0, 1, 0, -1, -1, 0, 0, 0, 0]
    labels = segment(_trace(rows, vz), "HalfCheetah", landing_steps=3, min_flight_steps=2)
    assert labels.tolist() == [
        "stance",
        "stance",
        "flight",
        "flight",
        "flight",
        "landing",
        "landing",
        "landing",
        "stance",
        "fallen",
    ]


def test_short_flight_or_rising_torso_is_not_a_landing() -> None:
    rows = [STANCE, AIR, STANCE, STANCE]
    assert "landing" not in segment(_trace(rows, [0, 0, -1, 0]), "Hopper", min_flight_steps=2)
    rows = [STANCE, AIR, AIR, STANCE]
    assert "landing" not in segment(_trace(rows, [0, 0, 0, 0.5]), "Hopper")


def test_no_landing_across_an_episode_boundary() -> None:
    rows = [AIR, AIR, AIR, STANCE]
    labels = segment(_trace(rows, [-1] * 4, episode=[0, 0, 0, 1]), "Walker2d")
    assert labels.tolist() == ["flight", "flight", "flight", "stance"]


def test_swimmers_swim() -> None:
    labels = segment(_trace([AIR] * 3, [0] * 3), "Swimmer")
    assert set(labels) == {"swimming"}


def test_segments_split_at_label_and_episode() -> None:
    labels = np.array(["a", "a", "b", "b", "b"], dtype=object)
    assert segments(labels, np.array([0, 0, 0, 1, 1])) == [
        ("a", 0, 2),
        ("b", 2, 3),
        ("b", 3, 5),
    ]


@pytest.mark.parametrize("bad", [0, -1, 1.5])
def test_bad_arguments(bad) -> None:
    with pytest.raises(ValueError, match="landing_steps: expected an int >= 1"):
        segment(_trace([STANCE], [0]), "Hopper", landing_steps=bad)
