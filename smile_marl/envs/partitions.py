"""Partitions of a robot's actuators into agents, MaMuJoCo's named factorizations among them.

A partition is a tuple of agents, each a tuple of actuator indices (agent order, then the order
of its actions). :func:`resolve_partition` reads one from what a user writes:

* ``"joints"``: one agent per actuator (smile_marl's default, SMILE's decomposition);
* a name of :data:`NAMED_PARTITIONS` for the robot (MaMuJoCo's factorizations: ``"2x3"`` for
  HalfCheetah, ``"4x2"`` for Ant, ...), with MaMuJoCo's (``gymnasium_robotics`` 1.4's
  ``mamujoco_v1``) assignment of actuators to agents and its order of actions within an agent;
* a list of groups, each a list of actuator names or of the joint names their actuators drive
  (Gymnasium's Hopper, Walker2d, Swimmer and Ant leave their actuators unnamed).

Every actuator belongs to exactly one agent; anything else is a ValueError naming the group and
the actuator or joint.

==============  ==========  ======================================================================
robot           name        agents (joints, in each agent's action order)
==============  ==========  ======================================================================
HalfCheetah     ``2x3``     (bthigh, bshin, bfoot), (fthigh, fshin, ffoot)
HalfCheetah     ``6x1``     one per joint
Hopper          ``3x1``     one per joint
Walker2d        ``2x3``     (foot, leg, thigh), (foot_left, leg_left, thigh_left)
Swimmer         ``2x1``     one per joint
Ant             ``2x4``     (hip_1, ankle_1, hip_2, ankle_2), (hip_3, ankle_3, hip_4, ankle_4)
Ant             ``2x4d``    (hip_1, ankle_1, hip_4, ankle_4), (hip_2, ankle_2, hip_3, ankle_3)
Ant             ``4x2``     (hip_1, ankle_1), (hip_2, ankle_2), (hip_3, ankle_3), (hip_4, ankle_4)
Ant             ``8x1``     one per joint (smile_marl's name; MaMuJoCo has none)
Humanoid        ``9|8``     abdomen and arms (9), legs (8)
==============  ==========  ======================================================================

``tests/envs/test_partitions.py`` compares every MaMuJoCo name with ``mamujoco_v1``'s own table.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["NAMED_PARTITIONS", "AgentPartition", "resolve_partition"]

_W = ("thigh_joint", "leg_joint", "foot_joint")
_WL = ("thigh_left_joint", "leg_left_joint", "foot_left_joint")
_HC = ("bthigh", "bshin", "bfoot", "fthigh", "fshin", "ffoot")
_LEG = {k: (f"hip_{k}", f"ankle_{k}") for k in (1, 2, 3, 4)}  # Ant's legs
_ARMS = ("abdomen_x", "abdomen_y", "abdomen_z", "right_shoulder1", "right_shoulder2",
         "right_elbow", "left_shoulder1", "left_shoulder2", "left_elbow")  # fmt: skip
_LEGS = ("right_hip_x", "right_hip_y", "right_hip_z", "right_knee", "left_hip_x", "left_hip_y",
         "left_hip_z", "left_knee")  # fmt: skip

#: robot (the env id's robot, ``HalfCheetah``) → name → agents, each a tuple of joint names.
NAMED_PARTITIONS: dict[str, dict[str, tuple[tuple[str, ...], ...]]] = {
    "HalfCheetah": {"2x3": (_HC[:3], _HC[3:]), "6x1": tuple((j,) for j in _HC)},
    "Hopper": {"3x1": tuple((j,) for j in _W)},
    "Walker2d": {"2x3": (_W[::-1], _WL[::-1])},
    "Swimmer": {"2x1": (("motor1_rot",), ("motor2_rot",))},
    "Ant": {
        "2x4": (_LEG[1] + _LEG[2], _LEG[3] + _LEG[4]),
        "2x4d": (_LEG[1] + _LEG[4], _LEG[2] + _LEG[3]),
        "4x2": tuple(_LEG[k] for k in (1, 2, 3, 4)),
        "8x1": tuple((j,) for k in (4, 1, 2, 3) for j in _LEG[k]),  # our joint order
    },
    "Humanoid": {"9|8": (_ARMS, _LEGS)},
}


def _robot(env_id: str) -> str:
    """``smile/HalfCheetahJoints-v0`` → ``HalfCheetah``."""
    name = env_id.split("/")[-1].split("-v")[0]
    return name[: -len("Joints")] if name.endswith("Joints") else name


def resolve_partition(
    decomposition: Any, partition: Any, *, env_id: str = ""
) -> tuple[tuple[int, ...], ...]:
    """The agents of ``partition`` as tuples of actuator indices (see the module).

    ``decomposition``: the robot's :class:`~smile_marl.envs.decomposition.Decomposition`;
    ``env_id``: its env id, for the named partitions."""
    n = decomposition.n_agents
    if isinstance(partition, str):
        if partition == "joints":
            return tuple((i,) for i in range(n))
        named = NAMED_PARTITIONS.get(_robot(env_id), {})
        if partition not in named:
            raise ValueError(
                f"partition {partition!r}: expected 'joints', a list of actuator groups, or "
                f"one of {sorted(named) or 'no name'} for {env_id or 'this robot'}"
            )
        partition = named[partition]
    if not isinstance(partition, Sequence) or not partition:
        raise ValueError(
            f"partition: expected 'joints', a name, or a non-empty list of groups of actuator "
            f"(or joint) names, got {partition!r}"
        )
    by_name: dict[str, int] = {}
    for i, (act, joint) in enumerate(zip(decomposition.actuator_names, decomposition.joint_names)):
        by_name[joint] = i
        if not act.startswith("#"):  # an unnamed actuator is '#<index>'
            by_name[act] = i
    agents: list[tuple[int, ...]] = []
    owner: dict[int, int] = {}
    for g, group in enumerate(partition):
        if isinstance(group, str) or not isinstance(group, Sequence) or not group:
            raise ValueError(
                f"partition group {g}: expected a non-empty list of actuator or joint names, "
                f"got {group!r}"
            )
        ids = []
        for name in group:
            if not isinstance(name, str):
                raise ValueError(
                    f"partition group {g}: expected actuator or joint names (strings), got "
                    f"{name!r}: a partition is a flat list of groups, not nested deeper"
                )
            if name not in by_name:
                raise ValueError(
                    f"partition group {g}: {name!r} names no actuator or actuated joint of this "
                    f"robot; its joints: {list(decomposition.joint_names)}"
                )
            i = by_name[name]
            if i in owner:
                where = "twice in it" if owner[i] == g else f"also in group {owner[i]}"
                raise ValueError(
                    f"partition group {g}: the actuator of joint "
                    f"{decomposition.joint_names[i]!r} is {where}; each actuator is one agent's"
                )
            owner[i] = g
            ids.append(i)
        agents.append(tuple(ids))
    missing = [decomposition.joint_names[i] for i in range(n) if i not in owner]
    if missing:
        raise ValueError(
            f"partition: the actuators of joints {missing} are in no group; every actuator is "
            "one agent's"
        )
    return tuple(agents)


@dataclass(frozen=True)
class AgentPartition:
    """The agents of a partition and how their actions reach the actuators.

    Attributes:
        groups: ``[m]`` tuples of actuator indices, one per agent, in its action order.
        width: ``A``, every agent's action width (the largest group's size).
        action_index: ``[nu]``: actuator ``j``'s control is ``action.reshape(m * A)[index[j]]``.
        pad_mask: ``[m, A]`` bool, True at the action entries no actuator reads (agents of
            smaller groups, padded at the end; the env ignores them).
        ctrl_low, ctrl_high: ``[m, A]`` each entry's actuator control range (padding: -1, 1).
        adjacency: ``[m, m]`` bool: agents whose groups hold kinematically adjacent joints.
    """

    groups: tuple[tuple[int, ...], ...]
    width: int
    action_index: np.ndarray
    pad_mask: np.ndarray
    ctrl_low: np.ndarray
    ctrl_high: np.ndarray
    adjacency: np.ndarray

    @property
    def n_agents(self) -> int:
        return len(self.groups)

    @classmethod
    def build(cls, decomposition: Any, groups: tuple[tuple[int, ...], ...]) -> AgentPartition:
        m, width = len(groups), max(len(g) for g in groups)
        index = np.zeros(decomposition.n_agents, dtype=np.int64)
        pad = np.ones((m, width), dtype=bool)
        lo, hi = -np.ones((m, width)), np.ones((m, width))
        for g, group in enumerate(groups):
            for k, j in enumerate(group):
                index[j] = g * width + k
                pad[g, k] = False
                lo[g, k], hi[g, k] = decomposition.ctrl_range[j]
        adj = decomposition.adjacency
        adjacency = np.array(
            [[a != b and bool(adj[np.ix_(ga, gb)].any()) for b, gb in enumerate(groups)]
             for a, ga in enumerate(groups)], dtype=bool,
        )  # fmt: skip
        return cls(groups, width, index, pad, lo, hi, adjacency)
