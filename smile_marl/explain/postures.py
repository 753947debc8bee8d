"""Posture segmentation from the physical state: foot contacts and the torso's velocity.

Each recorded step gets one label. For the robots that walk on the floor (HalfCheetah, Hopper,
Walker2d, Ant, Humanoid, and any robot not listed in :data:`FLOATING`):

===========  ===========================================================================
label        rule (checked in this order)
===========  ===========================================================================
``fallen``   the root body (torso) touches the floor, e.g. HalfCheetah on its back
``flight``   no body touches the floor: jumping, between two strides
``landing``  a body touches the floor within ``landing_steps`` steps of a touchdown that
             ends a flight of at least ``min_flight_steps`` steps, with the torso moving down
             (vertical velocity ``< 0``) at touchdown
``stance``   some body other than the root touches the floor: walking, pushing off
===========  ===========================================================================

The swimmers (:data:`FLOATING`) never touch the floor; all their steps are ``swimming``.
Segments never cross an episode boundary.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

__all__ = ["DESCRIPTIONS", "FLOATING", "ORDER", "Steps", "segment", "segments"]


class Steps(Protocol):
    """What :func:`segment` reads of a recording (a :class:`~smile_marl.explain.trace.Trace`,
    or any per-step record): ``ground`` ``[T, nbody]`` bool, ``root_vel`` ``[T, 3]``,
    ``episode`` ``[T]``."""

    ground: np.ndarray
    root_vel: np.ndarray
    episode: np.ndarray


ORDER = ("stance", "flight", "landing", "fallen", "swimming")
DESCRIPTIONS = {
    "stance": "stance / walking: feet on the floor",
    "flight": "flight / jumping: no contact",
    "landing": "landing: touchdown after a flight",
    "fallen": "fallen: torso on the floor",
    "swimming": "swimming: no floor contact by design",
}
FLOATING = frozenset({"Swimmer", "ManySegmentSwimmer"})


def segment(
    trace: Steps, robot: str, *, landing_steps: int = 3, min_flight_steps: int = 2
) -> np.ndarray:
    """One label per step of ``trace`` (``[T]`` array of str), by the rules above."""
    for name, value in (("landing_steps", landing_steps), ("min_flight_steps", min_flight_steps)):
        if not isinstance(value, int) or value < 1:
            raise ValueError(f"{name}: expected an int >= 1, got {value!r}")
    T = len(trace.episode)
    if robot in FLOATING:
        return np.full(T, "swimming", dtype=object)
    ground = trace.ground
    root = ground[:, 1]
    other = ground[:, 2:].any(axis=1)
    labels = np.where(root, "fallen", np.where(other, "stance", "flight")).astype(object)
    flight_run = 0
    landing_left = 0
    for t in range(T):
        if t > 0 and trace.episode[t] != trace.episode[t - 1]:
            flight_run, landing_left = 0, 0
        if labels[t] == "flight":
            flight_run += 1
            landing_left = 0
            continue
        if flight_run >= min_flight_steps and trace.root_vel[t, 2] < 0 and labels[t] == "stance":
            landing_left = landing_steps
        flight_run = 0
        if landing_left > 0 and labels[t] == "stance":
            labels[t] = "landing"
            landing_left -= 1
        else:
            landing_left = 0
    return labels


def segments(labels: np.ndarray, episode: np.ndarray) -> list[tuple[str, int, int]]:
    """Maximal runs ``(label, start, stop)`` of equal labels within one episode."""
    out: list[tuple[str, int, int]] = []
    start = 0
    for t in range(1, len(labels) + 1):
        if t == len(labels) or labels[t] != labels[start] or episode[t] != episode[start]:
            out.append((str(labels[start]), start, t))
            start = t
    return out
