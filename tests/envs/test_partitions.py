"""Partitions of a robot's actuators into agents: MaMuJoCo's named factorizations with its own
assignment, lists of actuator or joint names, and the errors that name what is wrong.

MaMuJoCo's table is ``gymnasium_robotics``' ``obsk.get_parts_and_edges``: the installed package's
when there is one (the ``bench`` extra), else the file read from the 1.4.2 wheel, which pip
fetches (only numpy is needed to run it).
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import smile_marl
from smile_marl.envs.partitions import NAMED_PARTITIONS, resolve_partition

IDS = {
    "HalfCheetah": "smile/HalfCheetahJoints-v0",
    "Hopper": "smile/HopperJoints-v0",
    "Walker2d": "smile/Walker2dJoints-v0",
    "Swimmer": "smile/SwimmerJoints-v0",
    "Ant": "smile/AntJoints-v0",
    "Humanoid": "smile/HumanoidJoints-v0",
}
OBSK = "gymnasium_robotics/envs/multiagent_mujoco/obsk.py"


@pytest.fixture(scope="module")
def mamujoco_obsk(tmp_path_factory):
    spec = importlib.util.find_spec("gymnasium_robotics")
    if spec is not None and spec.origin is not None:
        path = Path(spec.origin).parents[1] / OBSK
    else:
        where = tmp_path_factory.mktemp("gymnasium_robotics")
        pip = subprocess.run(
            [sys.executable, "-m", "pip", "download", "-q", "--no-deps", "-d", str(where),
             "gymnasium_robotics==1.4.2"], capture_output=True, text=True, timeout=300,
        )  # fmt: skip
        assert pip.returncode == 0, f"pip could not fetch gymnasium_robotics: {pip.stderr[-2000:]}"
        (wheel,) = where.glob("*.whl")
        with zipfile.ZipFile(wheel) as z:
            path = where / "obsk.py"
            path.write_bytes(z.read(OBSK))
    loader = importlib.util.spec_from_file_location("mamujoco_obsk", path)
    module = importlib.util.module_from_spec(loader)
    loader.loader.exec_module(module)
    return module


def _dec(robot: str):
    return smile_marl.make(IDS[robot]).decomposition


@pytest.mark.parametrize(
    ("robot", "name"),
    [(r, n) for r, names in NAMED_PARTITIONS.items() for n in names if (r, n) != ("Ant", "8x1")],
)
def test_named_partitions_assign_actuators_as_mamujoco_does(robot, name, mamujoco_obsk) -> None:
    parts, _, _ = mamujoco_obsk.get_parts_and_edges(robot, name)
    theirs = tuple(tuple(node.act_ids for node in part) for part in parts)
    ours = resolve_partition(_dec(robot), name, env_id=IDS[robot])
    assert ours == theirs  # the same agents, each with its actions in the same order


def test_ant_8x1_is_ours_one_agent_per_joint(mamujoco_obsk) -> None:
    with pytest.raises(Exception, match="8x1"):
        mamujoco_obsk.get_parts_and_edges("Ant", "8x1")  # MaMuJoCo has no such name
    dec = _dec("Ant")
    assert resolve_partition(dec, "8x1", env_id=IDS["Ant"]) == resolve_partition(dec, "joints")


def test_joints_and_lists_of_actuator_or_joint_names() -> None:
    hc = _dec("HalfCheetah")
    assert resolve_partition(hc, "joints") == tuple((i,) for i in range(6))
    groups = [["ffoot", "fshin", "fthigh"], ["bthigh", "bshin", "bfoot"]]
    assert resolve_partition(hc, groups) == ((5, 4, 3), (0, 1, 2))  # in the order given
    walker = _dec("Walker2d")  # unnamed actuators: their joints name them
    assert resolve_partition(walker, [["thigh_joint", "thigh_left_joint"],
                                      ["leg_joint", "foot_joint", "leg_left_joint",
                                       "foot_left_joint"]]) == ((0, 3), (1, 2, 4, 5))  # fmt: skip


@pytest.mark.parametrize(
    ("partition", "needle"),
    [
        ("3x2", "partition '3x2': expected 'joints', a list of actuator groups, or one of "
                "['2x3', '6x1'] for smile/HalfCheetahJoints-v0"),
        ([["bthigh", "knee"]], "partition group 0: 'knee' names no actuator or actuated joint"),
        ([["bthigh", "bshin"], ["bshin"]], "partition group 1: the actuator of joint 'bshin' is "
                                           "also in group 0"),
        ([["bthigh", "bthigh"]], "the actuator of joint 'bthigh' is twice in it"),
        ([["bthigh", "bshin", "bfoot"]], "the actuators of joints ['fthigh', 'fshin', 'ffoot'] "
                                         "are in no group"),
        ([[]], "partition group 0: expected a non-empty list"),
        (["bthigh"], "partition group 0: expected a non-empty list"),
        ([], "partition: expected 'joints', a name, or a non-empty list"),
        (3, "partition: expected 'joints', a name, or a non-empty list"),
    ],
)  # fmt: skip
def test_bad_partitions_are_one_clear_error(partition, needle) -> None:
    with pytest.raises(ValueError) as err:
        resolve_partition(_dec("HalfCheetah"), partition, env_id=IDS["HalfCheetah"])
    assert needle in str(err.value)
