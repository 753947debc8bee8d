"""Actuators beyond one joint: tendon actuators (fixed and spatial) as agents, their local states
padded to equal widths, the adjacency over their joints, and actuators that move no joint.

The models are written for these tests: a planar walker whose legs have a hip, a knee and an
ankle; the back leg's knee and ankle are coupled by a fixed tendon, the front leg's hip and
knee are spanned by a spatial tendon (a "muscle" from the torso to the shin), and a site on the
torso carries a thruster.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import smile_marl
from smile_marl.envs.batched import BatchedJointsEnv
from smile_marl.envs.decomposition import Decomposition

ID = "smile/CustomJoints-v0"

WALKER = """<mujoco model="tendon_walker">
  <compiler angle="degree" inertiafromgeom="true"/>
  <option timestep="0.01"/>
  <default><joint limited="true" range="-60 60" damping="0.5" armature="0.05"/>
    <geom contype="1" conaffinity="1" friction="0.8 0.1 0.1"/>
    <general ctrllimited="true" ctrlrange="-1 1" gainprm="40"/></default>
  <worldbody>
    <geom name="floor" type="plane" size="40 40 0.1"/>
    <body name="torso" pos="0 0 0.6">
      <joint name="rootx" type="slide" axis="1 0 0" limited="false" damping="0"/>
      <joint name="rootz" type="slide" axis="0 0 1" limited="false" damping="0"/>
      <joint name="rooty" type="hinge" axis="0 1 0" limited="false" damping="0"/>
      <geom type="capsule" fromto="-0.4 0 0 0.4 0 0" size="0.06"/>
      <site name="jet" pos="0 0 0.05"/>
      <site name="anchor" pos="0.3 0 0.05"/>
      <body name="back_thigh" pos="-0.4 0 0">
        <joint name="back_hip" axis="0 1 0"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.2" size="0.04"/>
        <body name="back_shin" pos="0 0 -0.2">
          <joint name="back_knee" axis="0 1 0"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.2" size="0.035"/>
          <body name="back_foot" pos="0 0 -0.2">
            <joint name="back_ankle" axis="0 1 0"/>
            <geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.03"/>
          </body>
        </body>
      </body>
      <body name="front_thigh" pos="0.4 0 0">
        <joint name="front_hip" axis="0 1 0"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.2" size="0.04"/>
        <body name="front_shin" pos="0 0 -0.2">
          <joint name="front_knee" axis="0 1 0"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.2" size="0.035"/>
          <site name="insertion" pos="0 0 -0.1"/>
        </body>
      </body>
    </body>
  </worldbody>
  <tendon>
    <fixed name="back_coupling"><joint joint="back_knee" coef="1"/><joint joint="back_ankle" coef="0.5"/></fixed>
    <spatial name="front_muscle"><site site="anchor"/><site site="insertion"/></spatial>
  </tendon>
  <actuator>
    <motor name="back_hip" joint="back_hip" gear="40" ctrllimited="true" ctrlrange="-1 1"/>
    <general name="back_lift" tendon="back_coupling"/>
    <position name="front_pull" tendon="front_muscle" kp="20" ctrllimited="true" ctrlrange="-0.3 0.3"/>
    <motor name="thruster" site="jet" gear="0 0 1 0 0 0"/>
  </actuator>
</mujoco>"""  # noqa: E501


@pytest.fixture
def walker(tmp_path: Path) -> str:
    path = tmp_path / "tendon_walker.xml"
    path.write_text(WALKER)
    return str(path)


def test_an_actuator_that_moves_no_joint_is_refused_unless_ignored(walker) -> None:
    refused = r"actuator 'thruster' \(index 3\) has transmission mjTRN_SITE: it moves no joint"
    with pytest.raises(ValueError, match=refused + ".*ignore_actuators"):
        Decomposition.from_model(walker)
    with pytest.raises(ValueError, match=r"ignore_actuators: \['jet'\] name no actuator"):
        Decomposition.from_model(walker, ignore_actuators=["jet"])
    dec = Decomposition.from_model(walker, ignore_actuators=["thruster"])
    assert dec.actuator_names == ("back_hip", "back_lift", "front_pull")
    assert dec.actuator_ids.tolist() == [0, 1, 2]


def test_tendon_actuators_are_agents_of_the_joints_they_move(walker) -> None:
    dec = Decomposition.from_model(walker, ignore_actuators=["thruster"])
    joint = {n: i for i, n in enumerate(["rootx", "rootz", "rooty", "back_hip", "back_knee",
                                         "back_ankle", "front_hip", "front_knee"])}  # fmt: skip
    # a joint; a fixed tendon's two joints; a spatial tendon from the torso to the shin spans
    # the hip and the knee
    assert dec.agent_joints == (
        (joint["back_hip"],),
        (joint["back_knee"], joint["back_ankle"]),
        (joint["front_hip"], joint["front_knee"]),
    )
    assert dec.joint_names == ("back_hip", "back_coupling", "front_muscle")
    assert dec.joint_types == ("hinge", "tendon", "tendon")
    # the back hip and the coupled knee touch the thigh; the front leg joins the back one
    # through the torso (the hips hang from it)
    assert dec.adjacency.astype(int).tolist() == [[0, 1, 1], [1, 0, 0], [1, 0, 0]]
    np.testing.assert_array_equal(dec.ctrl_range, [[-1, 1], [-1, 1], [-0.3, 0.3]])


def test_the_env_pads_the_narrower_local_states_and_drives_only_its_agents(walker) -> None:
    env = smile_marl.make(ID, xml_file=walker, ignore_actuators=["thruster"])
    lay = env.layout
    assert env.possible_agents == ["joint_0", "joint_1", "joint_2"]
    assert lay.local_dim == 4 and lay.pad_mask.sum(1).tolist() == [2, 0, 0]
    assert lay.observation_labels(1)[:4] == ("qpos:back_knee", "qpos:back_ankle",
                                             "qvel:back_knee", "qvel:back_ankle")  # fmt: skip
    obs, _ = env.reset(seed=0)
    assert (obs["joint_0"][:4][lay.pad_mask[0]] == 0).all()
    env.step({a: np.full(1, 0.5, np.float32) for a in env.possible_agents})
    np.testing.assert_allclose(env.data.ctrl, [0.5, 0.5, 0.3, 0.0])  # clipped; thruster off


def test_a_tendon_robot_passes_pettingzoos_tests_and_batches_equally(walker) -> None:
    from pettingzoo.test import parallel_api_test, parallel_seed_test

    kw = {"xml_file": walker, "ignore_actuators": ["thruster"]}
    parallel_api_test(smile_marl.make(ID, **kw), num_cycles=50)
    parallel_seed_test(lambda: smile_marl.make(ID, **kw))
    b = BatchedJointsEnv(ID, num_envs=2, seed=3, **kw)
    envs = [smile_marl.make(ID, **kw) for _ in range(2)]
    obs = b.reset()
    first = [e.reset(seed=3 + k)[0] for k, e in enumerate(envs)]
    for k in range(2):
        np.testing.assert_array_equal(obs[k], np.stack(list(first[k].values())))
    rng = np.random.default_rng(0)
    for _ in range(40):
        act = rng.uniform(-1, 1, (2, 3)).astype(np.float32)
        out = b.step(act)
        for k, e in enumerate(envs):
            o, r, *_ = e.step({a: act[k, i : i + 1] for i, a in enumerate(e.possible_agents)})
            np.testing.assert_array_equal(out.observation[k], np.stack(list(o.values())))
            assert out.reward[k] == r["joint_0"]
        np.testing.assert_array_equal(b.fields.ctrl[:, 3], 0.0)
