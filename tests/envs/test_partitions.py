"""Partitions of a robot's actuators into agents: MaMuJoCo's named factorizations with its own
assignment, lists of actuator or joint names, and the errors that name what is wrong.

MaMuJoCo's table is ``gymnasium_robotics``' ``obsk.get_parts_and_edges``: the installed package's
when there is one (the ``bench`` extra), else the file read from the 1.4.2 wheel, which pip
fetches (only numpy is needed to run it).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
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
def mamujoco_obsk():
    """MaMuJoCo's obsk.py, from gymnasium_robotics (the test extra installs it; no download)."""
    pytest.importorskip("gymnasium_robotics", reason="the test extra installs gymnasium-robotics")
    spec = importlib.util.find_spec("gymnasium_robotics")
    assert spec is not None and spec.origin is not None
    path = Path(spec.origin).parents[1] / OBSK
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


# -- the envs with a partition --------------------------------------------------------------------
CHEETAH = "smile/HalfCheetahJoints-v0"


@pytest.mark.parametrize(
    ("env_id", "partition"),
    [(CHEETAH, "2x3"), ("smile/Walker2dJoints-v0", "2x3"), ("smile/AntJoints-v0", "4x2"),
     ("smile/HumanoidJoints-v0", "9|8"), ("smile/HopperJoints-v0", [["thigh_joint", "foot_joint"],
                                                                   ["leg_joint"]])],
)  # fmt: skip
def test_a_partitioned_env_passes_pettingzoos_tests(env_id, partition) -> None:
    from pettingzoo.test import parallel_api_test, parallel_seed_test

    env = smile_marl.make(env_id, partition=partition)
    groups = env.partition.groups
    assert env.possible_agents == [f"agent_{g}" for g in range(len(groups))]
    width = max(len(g) for g in groups)
    assert {env.action_space(a).shape for a in env.possible_agents} == {(width,)}
    assert len({env.observation_space(a).shape for a in env.possible_agents}) == 1
    parallel_api_test(env, num_cycles=50)
    parallel_seed_test(lambda: smile_marl.make(env_id, partition=partition))


def test_an_agent_drives_its_groups_actuators_in_order_and_observes_their_joints() -> None:
    env = smile_marl.make(CHEETAH, partition=[["ffoot", "fshin", "fthigh"],
                                              ["bthigh", "bshin", "bfoot"]])  # fmt: skip
    env.reset(seed=0)
    env.step({"agent_0": np.array([0.1, 0.2, 0.3], np.float32),
              "agent_1": np.array([-0.1, -0.2, -0.3], np.float32)})  # fmt: skip
    np.testing.assert_allclose(env.data.ctrl, [-0.1, -0.2, -0.3, 0.3, 0.2, 0.1], rtol=1e-6)
    labels = env.layout.observation_labels(0)[: env.layout.local_dim]
    assert labels == ("qpos:ffoot", "qvel:ffoot", "qpos:fshin", "qvel:fshin", "qpos:fthigh",
                      "qvel:fthigh")  # fmt: skip
    assert env.metadata["joint_names"]["agent_1"] == ("bthigh", "bshin", "bfoot")
    assert env.agent_adjacency.tolist() == [[False, True], [True, False]]  # thighs via the torso


def test_smaller_groups_are_padded_and_say_where() -> None:
    env = smile_marl.make("smile/HopperJoints-v0", partition=[["thigh_joint", "foot_joint"],
                                                            ["leg_joint"]])  # fmt: skip
    p, lay = env.partition, env.layout
    assert p.width == 2 and p.pad_mask.tolist() == [[False, False], [False, True]]
    assert lay.action_pad_mask.tolist() == p.pad_mask.tolist()  # the layout says where too
    assert lay.pad_mask.sum(1).tolist() == [0, 2]  # leg: one joint's qpos, qvel; then padding
    obs, _ = env.reset(seed=0)
    assert (obs["agent_1"][: lay.local_dim][lay.pad_mask[1]] == 0).all()
    env.step(
        {"agent_0": np.array([0.5, -0.5], np.float32), "agent_1": np.array([0.25, 0.9], np.float32)}
    )  # the padding entry is ignored
    np.testing.assert_allclose(env.data.ctrl, [0.5, 0.25, -0.5])
    with pytest.raises(ValueError, match=r"action for agent 'agent_1' must have shape \(2,\)"):
        env.step({"agent_0": np.zeros(2, np.float32), "agent_1": np.zeros(1, np.float32)})


def test_6x1_is_the_joints_env_under_other_names() -> None:
    a, b = smile_marl.make(CHEETAH), smile_marl.make(CHEETAH, partition="6x1")
    oa, _ = a.reset(seed=3)
    ob, _ = b.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(40):
        act = rng.uniform(-1, 1, 6).astype(np.float32)
        oa, ra, *_ = a.step({f"joint_{i}": act[i : i + 1] for i in range(6)})
        ob, rb, *_ = b.step({f"agent_{i}": act[i : i + 1] for i in range(6)})
        assert all(np.array_equal(oa[f"joint_{i}"], ob[f"agent_{i}"]) for i in range(6))
        assert ra["joint_0"] == rb["agent_0"]


def test_the_batched_env_follows_the_pettingzoo_env_per_sub_env() -> None:
    from smile_marl.envs.batched import BatchedJointsEnv

    b = BatchedJointsEnv("smile/AntJoints-v0", num_envs=3, seed=5, partition="2x4")
    envs = [smile_marl.make("smile/AntJoints-v0", partition="2x4") for _ in range(3)]
    obs = b.reset()
    first = [e.reset(seed=5 + k)[0] for k, e in enumerate(envs)]
    for k in range(3):
        np.testing.assert_array_equal(obs[k], np.stack([first[k][a] for a in envs[k].agents]))
    rng = np.random.default_rng(1)
    for _ in range(30):
        act = rng.uniform(-1, 1, (3, 2, 4)).astype(np.float32)
        out = b.step(act)
        for k, e in enumerate(envs):
            o, r, term, _, _ = e.step({a: act[k, g] for g, a in enumerate(e.possible_agents)})
            np.testing.assert_array_equal(out.observation[k], np.stack([o[a] for a in o]))
            assert out.reward[k] == r["agent_0"] and out.terminated[k] == term["agent_0"]
        if out.terminated.any() or out.truncated.any():
            break
    with pytest.raises(ValueError, match=r"action must have shape \(3, 2, 4\) or \(3, 8\)"):
        b.step(np.zeros((3, 8, 1), np.float32))


@pytest.mark.torchrl
def test_torchrl_groups_the_agents_with_no_configuration() -> None:
    pytest.importorskip("torchrl")
    from torchrl.envs import PettingZooWrapper
    from torchrl.envs.utils import check_env_specs

    env = smile_marl.make_torchrl_env("smile/Walker2dJoints-v0", num_envs=4, seed=0,
                                      partition="2x3")  # fmt: skip
    check_env_specs(env)
    assert env.group == "agent" and env.full_action_spec["agent", "action"].shape == (4, 2, 3)
    wrapped = PettingZooWrapper(env=smile_marl.make("smile/Walker2dJoints-v0", partition="2x3"),
                                use_mask=False)  # fmt: skip
    assert wrapped.group_map == {"agent": ["agent_0", "agent_1"]}
    check_env_specs(wrapped)
    with pytest.raises(ValueError, match="partition goes with view='joints'"):
        smile_marl.make_torchrl_env(CHEETAH, view="robot", partition="2x3")


def test_obs_k_follows_the_groups() -> None:
    env = smile_marl.make(CHEETAH, partition="2x3", obs_k=1)
    lay = env.layout
    assert lay.neighbours == ((1,), (0,))  # the legs meet at the torso
    assert lay.local_dim == 12 and not lay.pad_mask.any()  # each leg sees both legs
    assert lay.observation_labels(1)[:2] == ("qpos:fthigh", "qvel:fthigh")


@pytest.mark.parametrize("groups", [[["bthigh", ["bshin"]], ["bfoot"]], [[["bthigh"]]], [[3]]])
def test_a_nested_or_non_string_group_is_one_value_error(groups) -> None:
    with pytest.raises(ValueError, match=r"partition group 0: expected actuator or joint names"):
        smile_marl.make("smile/HalfCheetahJoints-v0", partition=groups)
