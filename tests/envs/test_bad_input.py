"""Bad input gets a ValueError naming the agent, raised before the simulation moves."""

from __future__ import annotations

import numpy as np
import pytest

import smile_marl

ENV_ID = "smile/HalfCheetahJoints-v0"


@pytest.fixture
def env():
    e = smile_marl.make(ENV_ID)
    e.reset(seed=0)
    e.step({a: np.zeros(1, np.float32) for a in e.agents})
    return e


def _good(env) -> dict:
    return {a: np.full(1, 0.5, np.float32) for a in env.agents}


def _snapshot(env):
    return (env.data.qpos.copy(), env.data.qvel.copy(), env.data.time, env._steps, env.agents[:])


def _assert_unchanged(env, snap) -> None:
    qpos, qvel, time, steps, agents = snap
    np.testing.assert_array_equal(env.data.qpos, qpos)
    np.testing.assert_array_equal(env.data.qvel, qvel)
    assert env.data.time == time and env._steps == steps and env.agents == agents


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda acts: acts.pop("joint_3"), r"missing action for agent\(s\) \['joint_3'\]"),
        (
            lambda acts: acts.update(joint_9=np.zeros(1, np.float32)),
            r"unknown agent\(s\) \['joint_9'\]",
        ),
        (
            lambda acts: acts.update(joint_2=np.zeros(2, np.float32)),
            r"'joint_2' must have shape \(1,\).*got shape \(2,\)",
        ),
        (
            lambda acts: acts.update(joint_2=np.float32(0.1)),
            r"'joint_2' must have shape \(1,\).*got shape \(\)",
        ),
        (
            lambda acts: acts.update(joint_1=np.array([np.nan], np.float32)),
            r"'joint_1' is not finite",
        ),
        (lambda acts: acts.update(joint_5=np.array([np.inf])), r"'joint_5' is not finite"),
        (lambda acts: acts.update(joint_0=np.array(["a"])), r"'joint_0' must be numeric"),
        (lambda acts: acts.update(joint_4=np.array([1j])), r"'joint_4' must be numeric"),
        (lambda acts: acts.update(joint_4=None), r"'joint_4' must be numeric"),
    ],
)
def test_bad_actions_raise_value_error_naming_the_agent(env, mutate, match) -> None:
    actions = _good(env)
    mutate(actions)
    snap = _snapshot(env)
    with pytest.raises(ValueError, match=match):
        env.step(actions)
    _assert_unchanged(env, snap)
    env.step(_good(env))  # the env is still usable


def test_actions_must_be_a_mapping(env) -> None:
    snap = _snapshot(env)
    with pytest.raises(ValueError, match="must be a dict"):
        env.step(np.zeros(6, np.float32))
    _assert_unchanged(env, snap)


def test_valid_non_array_actions_are_accepted(env) -> None:
    ref = smile_marl.make(ENV_ID)
    ref.reset(seed=0)
    ref.step({a: np.zeros(1, np.float32) for a in ref.agents})
    env.step({a: [0.25] for a in env.agents})  # lists of floats
    ref.step({a: np.array([0.25]) for a in ref.agents})
    np.testing.assert_array_equal(env.state(), ref.state())
    env.step({a: np.array([0]) for a in env.agents})  # integer arrays


def test_out_of_range_actions_are_clipped_to_the_control_range(env) -> None:
    clipped = smile_marl.make(ENV_ID)
    clipped.reset(seed=0)
    clipped.step({a: np.zeros(1, np.float32) for a in clipped.agents})
    _, r1, *_ = env.step({a: np.array([5.0], np.float32) for a in env.agents})
    _, r2, *_ = clipped.step({a: np.array([1.0], np.float32) for a in clipped.agents})
    np.testing.assert_array_equal(env.data.ctrl, np.ones(6))
    np.testing.assert_array_equal(env.state(), clipped.state())
    assert r1 == r2


def test_step_before_reset_and_after_the_end_are_clear_errors() -> None:
    env = smile_marl.make(ENV_ID, max_cycles=2)
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})
    env.reset(seed=0)
    for _ in range(2):
        env.step(_good(env))
    assert env.agents == []
    with pytest.raises(RuntimeError, match="episode ended"):
        env.step({a: np.zeros(1, np.float32) for a in env.possible_agents})


def test_unknown_agent_in_space_lookup() -> None:
    env = smile_marl.make(ENV_ID)
    with pytest.raises(ValueError, match="unknown agent 'joint_6'"):
        env.action_space("joint_6")
    with pytest.raises(ValueError, match="unknown agent 'x'"):
        env.observation_space("x")


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"ctrl_cost_wieght": 0.1}, r"unknown argument\(s\) \['ctrl_cost_wieght'\]"),
        ({"max_cycles": 0}, "max_cycles must be a positive int"),
        ({"max_cycles": 1.5}, "max_cycles must be a positive int"),
        ({"render_mode": "ansi"}, "render_mode must be"),
        ({"frame_skip": 0}, "frame_skip must be a positive int"),
        ({"ctrl_cost_weight": float("nan")}, "ctrl_cost_weight must be a finite number"),
        ({"xml_file": "no_such_robot.xml"}, "xml_file 'no_such_robot.xml'"),
    ],
)
def test_bad_constructor_arguments(kwargs, match) -> None:
    with pytest.raises(ValueError, match=match):
        smile_marl.make(ENV_ID, **kwargs)


def test_bad_range_argument() -> None:
    with pytest.raises(ValueError, match="healthy_z_range must be a"):
        smile_marl.make("smile/HopperJoints-v0", healthy_z_range=(2.0, 1.0))


def test_bad_max_cycles_assigned_after_construction_is_caught_before_stepping(env) -> None:
    env.max_cycles = -3
    snap = _snapshot(env)
    with pytest.raises(ValueError, match="max_cycles"):
        env.step(_good(env))
    _assert_unchanged(env, snap)


@pytest.mark.parametrize("env_id", ["smile/HalfCheetahJoints-v0", "smile/AntJoints-v0"])
def test_unstable_simulation_ends_the_episode_with_a_flag_not_a_crash(env_id) -> None:
    env = smile_marl.make(env_id)
    env.reset(seed=0)
    env.data.qvel[:] = 1e12  # diverges inside the next mj_step
    obs, rew, term, trunc, infos = env.step({a: np.zeros(1, np.float32) for a in env.agents})
    assert all(trunc.values()) and not any(term.values())
    assert all(info["unstable"] for info in infos.values())
    assert all(r == 0.0 for r in rew.values())
    assert all(np.isfinite(o).all() for o in obs.values())
    assert env.agents == []
    obs, infos = env.reset(seed=1)
    assert not infos["joint_0"]["unstable"]


def test_nonfinite_state_never_reaches_the_observation() -> None:
    env = smile_marl.make(ENV_ID)
    env.reset(seed=0)
    env.data.qpos[2] = np.nan  # MuJoCo catches this at the next step and resets
    obs, _rew, _term, trunc, infos = env.step(_good(env))
    assert infos["joint_0"]["unstable"] and all(trunc.values())
    assert all(np.isfinite(o).all() for o in obs.values())


def test_state_dtype_is_checked_and_belongs_to_the_pettingzoo_env() -> None:
    from smile_marl.envs.batched import BatchedJointsEnv

    with pytest.raises(ValueError, match="state_dtype must be 'float64' or 'float32'"):
        smile_marl.make("smile/HopperJoints-v0", state_dtype="float16")
    with pytest.raises(ValueError, match="state_dtype"):
        BatchedJointsEnv("smile/HopperJoints-v0", 2, state_dtype="float32")
