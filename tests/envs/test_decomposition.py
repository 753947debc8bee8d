"""The generic decomposition of MuJoCo models and the observation layout."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import smile_marl
from smile_marl.envs.decomposition import Decomposition


def _xml(body: str, actuators: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(
        f"<mujoco><worldbody>{body}</worldbody><actuator>{actuators}</actuator></mujoco>"
    )


ARM = """
<body name="base"><joint name="yaw" type="hinge" axis="0 0 1"/><geom size="0.1"/>
  <body name="upper" pos="0 0 1"><joint name="lift" type="slide" axis="0 0 1"/><geom size="0.1"/>
    <body name="lower" pos="0 0 1"><joint name="elbow" type="hinge"/><geom size="0.1"/></body>
  </body>
  <body name="side" pos="1 0 0"><joint name="tilt" type="hinge"/><geom size="0.1"/></body>
</body>"""


def test_half_cheetah_agents_joints_and_adjacency() -> None:
    d = Decomposition.from_model("half_cheetah.xml")
    assert d.agents == tuple(f"joint_{i}" for i in range(6))
    assert d.joint_names == ("bthigh", "bshin", "bfoot", "fthigh", "fshin", "ffoot")
    # Joints touching the same link: the chain bfoot–bshin–bthigh–(torso)–fthigh–fshin–ffoot.
    edges = {tuple(sorted(e)) for e in zip(*np.nonzero(d.adjacency))}
    assert edges == {(0, 1), (1, 2), (0, 3), (3, 4), (4, 5)}
    assert d.agent_of_joint("fshin") == "joint_4"


def test_adjacency_is_symmetric_without_self_loops_for_every_robot() -> None:
    for env_id in smile_marl.registered_ids():
        adj = smile_marl.make(env_id).decomposition.adjacency
        assert adj.dtype == bool
        np.testing.assert_array_equal(adj, adj.T)
        assert not adj.diagonal().any()
        assert adj.any(axis=1).all(), f"{env_id}: every joint touches another"


def test_ant_hips_share_the_torso_and_each_ankle_its_hip() -> None:
    d = smile_marl.make("smile/AntJoints-v0").decomposition
    hips = [d.joint_names.index(f"hip_{k}") for k in range(1, 5)]
    for h in hips:
        assert all(d.adjacency[h, o] for o in hips if o != h)
    for k in range(1, 5):
        assert d.adjacency[d.joint_names.index(f"hip_{k}"), d.joint_names.index(f"ankle_{k}")]
        assert not d.adjacency[d.joint_names.index(f"ankle_{k}"), hips[k % 4]]


def test_generic_model_with_slide_and_hinge_joints() -> None:
    model = _xml(
        ARM,
        '<motor joint="elbow"/><motor joint="lift"/>'
        '<motor joint="yaw" ctrlrange="-2 2" ctrllimited="true"/>',
    )
    d = Decomposition.from_model(model)
    assert d.joint_names == ("elbow", "lift", "yaw")
    assert d.joint_types == ("hinge", "slide", "hinge")
    np.testing.assert_array_equal(d.ctrl_range[2], [-2, 2])
    assert np.isinf(d.ctrl_range[0]).all()
    a = d.adjacency
    assert a[0, 1] and a[1, 2] and not a[0, 2]  # elbow–lift–yaw chain


def test_from_a_gymnasium_env_and_a_path() -> None:
    env = gym.make("Hopper-v5")
    assert Decomposition.from_model(env).joint_names == ("thigh_joint", "leg_joint", "foot_joint")
    assert Decomposition.from_model("hopper.xml").n_agents == 3


@pytest.mark.parametrize(
    ("model", "match"),
    [
        (lambda: _xml('<body><joint type="hinge"/><geom size="1"/></body>', ""), "no actuator"),
        (
            lambda: _xml(
                '<body><joint name="b" type="ball"/><geom size="1"/></body>',
                '<motor name="m" joint="b"/>',
            ),
            "drives ball joint 'b'",
        ),
        (
            lambda: _xml(
                '<body><freejoint name="f"/><geom size="1"/></body>', '<motor name="m" joint="f"/>'
            ),
            "drives free joint 'f'",
        ),
        (
            lambda: _xml(
                '<body><joint name="h" type="hinge"/><geom size="1"/></body>',
                '<motor name="m1" joint="h"/><motor name="m2" joint="h"/>',
            ),
            "both drive joint 'h'",
        ),
        (
            lambda: mujoco.MjModel.from_xml_string(
                '<mujoco><worldbody><body><joint name="h" type="hinge"/><geom size="1"/>'
                '<site name="s"/>'
                '</body></worldbody><actuator><motor name="m" site="s"/></actuator></mujoco>'
            ),
            "transmission mjTRN_SITE",
        ),
    ],
)
def test_unsupported_models_are_clear_errors(model, match) -> None:
    with pytest.raises(ValueError, match=match):
        Decomposition.from_model(model())


def test_bad_source_type() -> None:
    with pytest.raises(ValueError, match=r"expected an mujoco\.MjModel"):
        Decomposition.from_model(42)


@pytest.mark.parametrize("env_id", smile_marl.registered_ids())
def test_layout_gathers_each_agents_own_joint_and_the_global_state(env_id: str) -> None:
    env = smile_marl.make(env_id)
    obs, _ = env.reset(seed=0)
    lay, dec = env.layout, env.decomposition
    state = env.state()
    assert state.shape == env.state_space.shape and state.dtype == np.float64
    assert lay.local_dim + lay.global_dim == lay.obs_dim
    for i, agent in enumerate(env.possible_agents):
        o = obs[agent]
        assert o.dtype == np.float32 and o.shape == env.observation_space(agent).shape
        labels = lay.observation_labels(i)
        joint = dec.joint_names[i]
        assert labels[0] == f"qpos:{joint}" and f"qvel:{joint}" in labels[: lay.local_dim]
        np.testing.assert_array_equal(
            o[lay.global_slice], state[lay.global_index].astype(np.float32)
        )
        # No other agent's joint appears in s_i or s_g.
        others = {f"qpos:{j}" for j in dec.joint_names if j != joint}
        assert not others & set(labels)
    meta = env.metadata["observation_layout"]
    assert meta["local_slice"] == (0, lay.local_dim) and meta["global_slice"] == (
        lay.local_dim,
        lay.obs_dim,
    )


def test_every_state_element_is_observed_by_someone() -> None:
    for env_id in smile_marl.registered_ids():
        lay = smile_marl.make(env_id).layout
        seen = set(lay.obs_index.ravel().tolist())
        assert seen == set(range(lay.state_dim)), env_id
