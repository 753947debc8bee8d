"""``smile/CustomJoints-v0``: your own MJCF as a joint-agent env (free or planar root)."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pettingzoo
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

import smile_marl
from smile_marl.envs.batched import BatchedJointsEnv
from smile_marl.envs.custom_robot import DEFAULT_XML

ID = "smile/CustomJoints-v0"

# A free-root tripod: a torso on a free joint and three one-hinge legs.
TRIPOD = """<mujoco model="tripod">
  <option timestep="0.01"/>
  <default><joint limited="true" range="-60 60" damping="0.5"/>
    <geom contype="1" conaffinity="1" friction="1 0.1 0.1"/>
    <motor ctrllimited="true" ctrlrange="-1 1" gear="30"/></default>
  <worldbody>
    <geom name="floor" type="plane" size="20 20 0.1"/>
    <body name="torso" pos="0 0 0.4">
      <freejoint name="root"/>
      <geom type="sphere" size="0.12"/>
      <body name="leg0" pos="0.15 0 0"><joint name="hip0" axis="0 1 0"/>
        <geom type="capsule" fromto="0 0 0 0.1 0 -0.3" size="0.03"/></body>
      <body name="leg1" pos="-0.08 0.13 0"><joint name="hip1" axis="1 0 0"/>
        <geom type="capsule" fromto="0 0 0 -0.05 0.1 -0.3" size="0.03"/></body>
      <body name="leg2" pos="-0.08 -0.13 0"><joint name="hip2" axis="1 0 0"/>
        <geom type="capsule" fromto="0 0 0 -0.05 -0.1 -0.3" size="0.03"/></body>
    </body>
  </worldbody>
  <actuator><motor joint="hip0"/><motor joint="hip1"/><motor joint="hip2"/></actuator>
</mujoco>"""

# A planar swimmer in x-y: slides along x and y, a hinge, two motors.
PLANAR_XY = """<mujoco model="xy">
  <option timestep="0.01" viscosity="0.1" density="4000"/>
  <worldbody>
    <body name="head">
      <joint name="sx" type="slide" axis="1 0 0"/><joint name="sy" type="slide" axis="0 1 0"/>
      <joint name="rot" type="hinge" axis="0 0 1"/>
      <geom type="capsule" fromto="0 0 0 -0.5 0 0" size="0.1"/>
      <body name="tail" pos="-0.5 0 0">
        <joint name="j1" type="hinge" axis="0 0 1" limited="true" range="-90 90"/>
        <geom type="capsule" fromto="0 0 0 -0.5 0 0" size="0.1"/>
        <body name="tip" pos="-0.5 0 0">
          <joint name="j2" type="hinge" axis="0 0 1" limited="true" range="-90 90"/>
          <geom type="capsule" fromto="0 0 0 -0.5 0 0" size="0.1"/></body></body>
    </body>
  </worldbody>
  <actuator><motor joint="j1" gear="50" ctrllimited="true" ctrlrange="-1 1"/>
    <motor joint="j2" gear="50" ctrllimited="true" ctrlrange="-1 1"/></actuator>
</mujoco>"""


def _xml(tmp_path: Path, text: str, name: str = "robot.xml") -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_the_default_is_the_crawler_with_a_planar_root() -> None:
    env = smile_marl.make(ID)
    assert env.robot.xml_path == DEFAULT_XML
    assert env.robot.root == {"body": "torso", "kind": "planar", "position_dims": 1, "x": 0,
                              "y": None, "z": 1, "nq": 3}  # fmt: skip
    assert env.decomposition.joint_names == ("back_hip", "back_knee", "front_hip", "front_knee")
    # global state: rootz, rooty and the root's three velocities; local: a joint's qpos, qvel
    assert (env.layout.local_dim, env.layout.global_dim, env.layout.state_dim) == (2, 5, 13)
    assert env.decomposition.adjacency[0, 1] and not env.decomposition.adjacency[1, 3]


def test_pettingzoo_make_and_the_api_tests_on_a_free_root_robot(tmp_path) -> None:
    path = _xml(tmp_path, TRIPOD)
    env = pettingzoo.make("parallel", ID, xml_file=path)
    assert env.possible_agents == ["joint_0", "joint_1", "joint_2"]
    assert env.robot.root["kind"] == "free" and env.robot.position_dims == 2
    # the state skips x and y (as Ant-v5): qpos[2:] (z, quaternion, 3 hinges), qvel (6 + 3)
    assert env.layout.state_dim == (7 + 3 - 2) + (6 + 3)
    parallel_api_test(smile_marl.make(ID, xml_file=path), num_cycles=200)
    parallel_seed_test(functools.partial(smile_marl.make, ID, xml_file=path), num_cycles=50)


def test_the_reward_is_forward_velocity_minus_control_cost(tmp_path) -> None:
    path = _xml(tmp_path, TRIPOD)
    env = smile_marl.make(ID, xml_file=path, ctrl_cost_weight=0.2, forward_reward_weight=2.0)
    env.reset(seed=3)
    x0, y0 = env.data.qpos[0], env.data.qpos[1]
    action = {a: np.array([0.5 - 0.3 * i], np.float32) for i, a in enumerate(env.agents)}
    _, rew, term, _, info = env.step(action)
    vx, vy = (env.data.qpos[0] - x0) / env.dt, (env.data.qpos[1] - y0) / env.dt
    a = np.array([0.5, 0.2, -0.1], np.float32)
    assert rew["joint_0"] == pytest.approx(2.0 * vx - 0.2 * float(np.sum(a**2)), rel=1e-6)
    assert info["joint_0"]["x_velocity"] == pytest.approx(vx)
    assert info["joint_0"]["y_velocity"] == pytest.approx(vy)
    assert "reward_survive" not in info["joint_0"] and not any(term.values())
    assert set(rew.values()) == {rew["joint_0"]}  # the team reward


def test_healthy_z_range_rewards_and_terminates(tmp_path) -> None:
    path = _xml(tmp_path, TRIPOD)
    env = smile_marl.make(ID, xml_file=path, healthy_z_range=(0.9, 2.0), healthy_reward=3.0)
    env.reset(seed=0)  # the torso starts at 0.4, below the range: unhealthy at once
    _, rew, term, trunc, info = env.step({a: np.zeros(1, np.float32) for a in env.agents})
    assert all(term.values()) and not any(trunc.values())
    assert info["joint_0"]["reward_survive"] == 0.0
    env = smile_marl.make(ID, xml_file=path, healthy_z_range=(0.0, 2.0), healthy_reward=3.0)
    env.reset(seed=0)
    _, rew, term, _, info = env.step({a: np.zeros(1, np.float32) for a in env.agents})
    assert not any(term.values()) and info["joint_0"]["reward_survive"] == 3.0
    assert rew["joint_0"] == pytest.approx(
        info["joint_0"]["reward_forward"] + info["joint_0"]["reward_ctrl"] + 3.0
    )
    keep = smile_marl.make(ID, xml_file=path, healthy_z_range=(0.9, 2.0),
                           terminate_when_unhealthy=False)  # fmt: skip
    keep.reset(seed=0)
    _, _, term, _, _ = keep.step({a: np.zeros(1, np.float32) for a in keep.agents})
    assert not any(term.values())


def test_a_planar_root_in_x_and_y_progresses_in_both(tmp_path) -> None:
    env = smile_marl.make(ID, xml_file=_xml(tmp_path, PLANAR_XY))
    assert env.robot.root["kind"] == "planar" and env.robot.position_dims == 2
    assert env.robot.root["z"] is None
    assert env.layout.state_dim == (5 - 2) + 5  # x, y skipped
    env.reset(seed=0)
    _, _, _, _, info = env.step({a: np.ones(1, np.float32) for a in env.agents})
    assert {"x_velocity", "y_velocity", "x_position", "y_position"} <= set(info["joint_0"])
    with pytest.raises(ValueError, match=r"healthy_z_range: the root body 'head' .* no height"):
        smile_marl.make(ID, xml_file=_xml(tmp_path, PLANAR_XY), healthy_z_range=(0, 1))


@pytest.mark.parametrize("num_envs", [1, 3])
def test_the_batched_env_is_the_pettingzoo_env_per_sub_env(tmp_path, num_envs: int) -> None:
    path = _xml(tmp_path, TRIPOD)
    kwargs = {"xml_file": path, "healthy_z_range": (0.2, 2.0)}
    batched = BatchedJointsEnv(ID, num_envs, seed=7, **kwargs)
    refs = [smile_marl.make(ID, **kwargs) for _ in range(num_envs)]
    obs = batched.reset()
    for k, ref in enumerate(refs):
        o, _ = ref.reset(seed=7 + k)
        np.testing.assert_array_equal(obs[k], np.stack([o[a] for a in ref.possible_agents]))
    rng = np.random.default_rng(0)
    for _ in range(60):
        action = rng.uniform(-1, 1, (num_envs, 3)).astype(np.float32)
        out = batched.step(action)
        for k, ref in enumerate(refs):
            if not ref.agents:
                continue
            o, r, term, _, _ = ref.step({a: action[k, i : i + 1]
                                         for i, a in enumerate(ref.possible_agents)})  # fmt: skip
            np.testing.assert_array_equal(out.state[k], ref.state())
            assert out.reward[k] == r["joint_0"] and out.terminated[k] == term["joint_0"]
        done = out.terminated | out.truncated
        if done.any():
            batched.reset(done)
            for k in np.flatnonzero(done):
                refs[k].reset()


def test_the_torchrl_env_takes_an_xml_file(tmp_path) -> None:
    pytest.importorskip("torchrl")
    from torchrl.envs.utils import check_env_specs

    env = smile_marl.make_torchrl_env(ID, num_envs=2, seed=0, xml_file=_xml(tmp_path, TRIPOD))
    check_env_specs(env)
    assert env.rollout(5)["next", "joint", "reward"].shape == (2, 5, 3, 1)


FIXED = """<mujoco><worldbody><body name="base"><geom type="box" size=".1 .1 .1"/>
  <body name="arm"><joint name="shoulder" axis="0 0 1"/>
    <geom type="capsule" fromto="0 0 0 .5 0 0" size=".05"/></body>
  </body></worldbody><actuator><motor joint="shoulder"/></actuator></mujoco>"""
BALL = FIXED.replace('<body name="base">', '<body name="base"><joint name="ball" type="ball"/>')
NOT_X = FIXED.replace('<body name="base">',
                      '<body name="base"><joint name="sz" type="slide" axis="0 0 1"/>')  # fmt: skip
DRIVEN = NOT_X.replace('axis="0 0 1"/>', 'axis="1 0 0"/>', 1).replace(
    '<motor joint="shoulder"/>', '<motor joint="shoulder"/><motor joint="sz"/>'
)
SITE = (
    FIXED.replace('<body name="base">', '<body name="base"><freejoint/>')
    .replace(
        '<geom type="box" size=".1 .1 .1"/>', '<geom type="box" size=".1 .1 .1"/><site name="jet"/>'
    )
    .replace(
        '<motor joint="shoulder"/>', '<motor joint="shoulder"/><motor name="thrust" site="jet"/>'
    )
)


@pytest.mark.parametrize(
    "text, match",
    [
        (FIXED, r"no body under the world has a joint \(bodies \['base'\]\): a fixed-base"),
        (BALL, r"the root body 'base' has joints \['ball'\] \(\['mjJNT_BALL'\]\); expected a free"),
        (
            NOT_X,
            r"the root body 'base' has no slide along x "
            r"\(its slides: \{'sz': \[0\.0, 0\.0, 1\.0\]\}\)",
        ),
        (DRIVEN, r"the root body 'base'\'s joints \['sz'\] are driven by actuators"),
        (
            SITE,
            r"actuator 'thrust' \(index 1\) has transmission mjTRN_SITE: it moves no joint; "
            r".*ignore_actuators",
        ),
        ("<mujoco><worldbody>", r"xml_file .*robot\.xml': MuJoCo could not load it"),
    ],
)
def test_an_unsupported_model_is_refused_naming_what(tmp_path, text: str, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        smile_marl.make(ID, xml_file=_xml(tmp_path, text))


def test_bad_arguments_name_the_argument(tmp_path) -> None:
    with pytest.raises(ValueError, match=r"xml_file '.*nope\.xml': no such file"):
        smile_marl.make(ID, xml_file=str(tmp_path / "nope.xml"))
    with pytest.raises(ValueError, match=r"xml_file must be the path of an MJCF file, got 3"):
        smile_marl.make(ID, xml_file=3)
    with pytest.raises(ValueError, match=r"healthy_z_range must be a \(low, high\) pair"):
        smile_marl.make(ID, healthy_z_range=(2.0, 1.0))
    with pytest.raises(ValueError, match=r"unknown argument\(s\) \['n_segments'\] for Custom"):
        smile_marl.make(ID, n_segments=3)


# dm_control's planar walker order: the root slides along z first, then x, then the pitch hinge.
Z_FIRST = PLANAR_XY.replace(
    '<joint name="sx" type="slide" axis="1 0 0"/><joint name="sy" type="slide" axis="0 1 0"/>',
    '<joint name="rz" type="slide" axis="0 0 1"/><joint name="rx" type="slide" axis="1 0 0"/>',
)


def test_a_planar_root_whose_slides_come_in_another_order(tmp_path) -> None:
    env = smile_marl.make(ID, xml_file=_xml(tmp_path, Z_FIRST))
    assert env.robot.root == {"body": "head", "kind": "planar", "position_dims": 1, "x": 1,
                              "y": None, "z": 0, "nq": 3}  # fmt: skip
    labels = env.layout.state_labels  # the observation leaves out x and keeps the height
    assert "qpos:rz" in labels and not any(lab.startswith("qpos:rx") for lab in labels)
    env.reset(seed=0)
    env.data.qpos[:] = np.arange(1.0, env.model.nq + 1)  # rz=1, rx=2, rot=3, j1=4, j2=5
    state = env.layout.state(env.data)
    assert state[labels.index("qpos:rz")] == 1.0 and 2.0 not in state[: env.model.nq - 1]
    _, _, _, _, infos = env.step({a: np.zeros(1, dtype=np.float32) for a in env.agents})
    assert next(iter(infos.values()))["x_position"] == pytest.approx(env.data.qpos[1])
