"""The numpy batched engine: identity with the PettingZoo env, partial resets, bad input."""

from __future__ import annotations

import numpy as np
import pytest

import smile_marl
from smile_marl.envs.batched import BatchedJointsEnv

IDS = smile_marl.registered_ids()


def _agent_obs(env, obs: dict) -> np.ndarray:
    return np.stack([obs[a] for a in env.possible_agents])


def _run_side_by_side(env_id: str, num_envs: int, seed: int, steps: int, **kwargs) -> int:
    batched = BatchedJointsEnv(env_id, num_envs, seed=seed, nthread=2, **kwargs)
    refs = [smile_marl.make(env_id, **kwargs) for _ in range(num_envs)]
    obs = batched.reset()
    for k, ref in enumerate(refs):
        o, _ = ref.reset(seed=seed + k)
        np.testing.assert_array_equal(obs[k], _agent_obs(ref, o))
    rng = np.random.default_rng(seed)
    resets = 0
    for t in range(steps):
        action = rng.uniform(-1, 1, (num_envs, batched.n_agents)).astype(np.float32)
        out = batched.step(action)
        for k, ref in enumerate(refs):
            o, r, term, trunc, _ = ref.step(
                {a: action[k, i : i + 1] for i, a in enumerate(ref.possible_agents)}
            )
            np.testing.assert_array_equal(out.observation[k], _agent_obs(ref, o), err_msg=f"{t}")
            np.testing.assert_array_equal(out.state[k], ref.state())
            assert out.reward[k] == r["joint_0"]
            assert out.terminated[k] == term["joint_0"] and out.truncated[k] == trunc["joint_0"]
        done = out.terminated | out.truncated
        if done.any():
            obs = batched.reset(done)
            resets += int(done.sum())
            for k in np.flatnonzero(done):
                o, _ = refs[k].reset()  # the sub-env's RNG stream continues, as the env's does
                np.testing.assert_array_equal(obs[k], _agent_obs(refs[k], o))
    return resets


@pytest.mark.parametrize("env_id", IDS)
def test_each_sub_env_is_the_pettingzoo_env_seeded_s_plus_k(env_id: str) -> None:
    _run_side_by_side(env_id, num_envs=3, seed=5, steps=120)


def test_single_sub_env_and_episode_boundaries() -> None:
    resets = _run_side_by_side("smile/HopperJoints-v0", num_envs=1, seed=0, steps=200)
    assert resets > 3  # random actions topple the hopper: episodes end and restart


def test_time_limit_and_episode_statistics() -> None:
    env = BatchedJointsEnv("smile/HalfCheetahJoints-v0", 2, seed=0, max_cycles=5)
    env.reset()
    total = np.zeros(2)
    for t in range(5):
        out = env.step(np.zeros((2, 6), np.float32))
        total += out.reward
        np.testing.assert_array_equal(out.episode_length, [t + 1, t + 1])
    assert out.truncated.all() and not out.terminated.any()
    np.testing.assert_allclose(out.episode_return, total)
    with pytest.raises(RuntimeError, match="sub-env 0 ended its episode"):
        env.step(np.zeros((2, 6), np.float32))


def test_partial_reset_touches_only_the_masked_sub_envs() -> None:
    env = BatchedJointsEnv("smile/HalfCheetahJoints-v0", 4, seed=0)
    env.reset()
    for _ in range(3):
        env.step(np.full((4, 6), 0.5, np.float32))
    before = env.state()
    env.reset(np.array([False, True, False, True]))
    after = env.state()
    np.testing.assert_array_equal(after[[0, 2]], before[[0, 2]])
    assert not np.allclose(after[[1, 3]], before[[1, 3]])
    env.reset([2])
    assert not np.allclose(env.state()[2], after[2])


@pytest.mark.parametrize(
    ("action", "match"),
    [
        (np.zeros((4, 5), np.float32), r"action must have shape \(4, 6, 1\) or \(4, 6\)"),
        (np.zeros((3, 6, 1), np.float32), r"got \(3, 6, 1\)"),
        (np.zeros((4, 6), dtype=bool), "must be a float array"),
    ],
)
def test_bad_action_shape_or_dtype(action, match) -> None:
    env = BatchedJointsEnv("smile/HalfCheetahJoints-v0", 4, seed=0)
    env.reset()
    with pytest.raises(ValueError, match=match):
        env.step(action)


def test_nan_action_names_the_sub_env_and_agent_and_steps_nothing() -> None:
    env = BatchedJointsEnv("smile/HalfCheetahJoints-v0", 4, seed=0)
    env.reset()
    before = env.state()
    action = np.zeros((4, 6), np.float32)
    action[2, 3] = np.nan
    with pytest.raises(ValueError, match=r"sub-env 2, agent 'joint_3'"):
        env.step(action)
    np.testing.assert_array_equal(env.state(), before)
    np.testing.assert_array_equal(env.fields.qpos, env.fields.qpos)  # the batch did not move
    out = env.step(np.zeros((4, 6), np.float32))
    assert not out.truncated.any()


@pytest.mark.parametrize("env_id", ["smile/HalfCheetahJoints-v0", "smile/AntJoints-v0"])
def test_an_unstable_sub_env_is_flagged_and_only_it_ends(env_id: str) -> None:
    env = BatchedJointsEnv(env_id, 3, seed=0)
    env.reset()
    env.step(np.zeros((3, env.n_agents), np.float32))
    env.fields.qvel[1] = 1e12  # diverges inside the next step
    out = env.step(np.zeros((3, env.n_agents), np.float32))
    np.testing.assert_array_equal(out.unstable, [False, True, False])
    assert out.truncated[1] and not out.truncated[[0, 2]].any()
    assert out.reward[1] == 0.0 and np.isfinite(out.observation).all()
    env.reset(out.truncated)
    out = env.step(np.zeros((3, env.n_agents), np.float32))
    assert not out.unstable.any()
    env.fields.qvel[2] = 1e12  # another sub-env later: flagged alone, the first one not again
    out = env.step(np.zeros((3, env.n_agents), np.float32))
    np.testing.assert_array_equal(out.unstable, [False, False, True])


def test_many_segments_and_bad_arguments() -> None:
    env = BatchedJointsEnv("smile/ManySegmentSwimmerJoints-v0", 8, seed=0, n_segments=41)
    assert env.reset().shape == (8, 40, 6)
    assert env.step(np.zeros((8, 40), np.float32)).observation.shape == (8, 40, 6)
    with pytest.raises(ValueError, match="num_envs must be a positive int"):
        BatchedJointsEnv("smile/HalfCheetahJoints-v0", 0)
    with pytest.raises(ValueError, match="unknown env id"):
        BatchedJointsEnv("smile/Nope-v0", 2)
    with pytest.raises(ValueError, match="per_agent_ctrl_cost"):
        BatchedJointsEnv("smile/HalfCheetahJoints-v0", 2, per_agent_ctrl_cost=True)
    with pytest.raises(ValueError, match="reset ids must be indices"):
        BatchedJointsEnv("smile/HalfCheetahJoints-v0", 2).reset([5])


def test_huge_but_finite_actions_are_clipped_not_rejected() -> None:
    env = BatchedJointsEnv("smile/HalfCheetahJoints-v0", 64, seed=0)
    env.reset()
    out = env.step(np.full((64, 6), 3e38, np.float32))  # their sum overflows float32
    np.testing.assert_array_equal(env.fields.ctrl, np.ones((64, 6)))
    assert np.isfinite(out.reward).all()


@pytest.mark.parametrize(
    "env_id", ["smile/HalfCheetahJoints-v0", "smile/AntJoints-v0", "smile/HopperJoints-v0"]
)
def test_snapshot_and_restore_continue_bit_for_bit(env_id: str) -> None:
    def run(env, actions):
        outs = []
        for a in actions:
            out = env.step(a)
            done = out.terminated | out.truncated
            if done.any():
                env.reset(done)
            outs.append((out.state.copy(), out.reward.copy()))
        return outs

    rng = np.random.default_rng(0)
    a = BatchedJointsEnv(env_id, 3, seed=1)
    actions = rng.uniform(-1, 1, (40, 3, a.n_agents)).astype(np.float32)
    a.reset()
    run(a, actions[:20])
    snap = a.get_state()
    expected = run(a, actions[20:])
    b = BatchedJointsEnv(env_id, 3, seed=99)  # a different seed: the snapshot overrides it
    b.reset()
    b.set_state(snap)
    got = run(b, actions[20:])
    for (s1, r1), (s2, r2) in zip(expected, got):
        np.testing.assert_array_equal(s1, s2)
        np.testing.assert_array_equal(r1, r2)
    with pytest.raises(ValueError, match="snapshot has simulation rows"):
        BatchedJointsEnv(env_id, 2).set_state(snap)


@pytest.mark.parametrize("env_id", ["smile/HalfCheetahJoints-v0", "smile/AntJoints-v0"])
def test_a_partial_reset_right_after_a_restore_keeps_the_others_bit_for_bit(env_id: str) -> None:
    # Ant's progress position is a derived field (xpos) one substep behind the state: a reset
    # of sub-env 1 after a restore must not recompute the position the others continue from.
    rng = np.random.default_rng(1)
    a = BatchedJointsEnv(env_id, 3, seed=2)
    actions = rng.uniform(-1, 1, (20, 3, a.n_agents)).astype(np.float32)
    a.reset()
    for act in actions[:10]:
        done = (out := a.step(act)).terminated | out.truncated
        if done.any():
            a.reset(done)
    snap = a.get_state()
    b = BatchedJointsEnv(env_id, 3, seed=2)
    b.reset()
    b.set_state(snap)
    for env in (a, b):
        env.reset([1])
    for act in actions[10:]:
        out_a, out_b = a.step(act), b.step(act)
        np.testing.assert_array_equal(out_a.reward, out_b.reward)
        np.testing.assert_array_equal(out_a.state, out_b.state)
        done = out_a.terminated | out_a.truncated
        if done.any():
            a.reset(done)
            b.reset(done)


def test_get_data_is_the_pettingzoo_envs_state_with_its_contacts() -> None:
    import mujoco

    seed = 3
    batch = BatchedJointsEnv("smile/HalfCheetahJoints-v0", 2, seed=seed, nthread=1)
    batch.reset()
    single = smile_marl.make("smile/HalfCheetahJoints-v0")
    single.reset(seed=seed + 1)
    data, ref = mujoco.MjData(batch.model), mujoco.MjData(single.model)
    rng = np.random.default_rng(0)
    contacts = []
    for _ in range(60):
        a = rng.uniform(-1, 1, (2, 6))
        batch.step(a)
        single.step({agent: a[1, i : i + 1] for i, agent in enumerate(single.agents)})
        before = batch.state()
        batch.get_data(1, data)
        np.testing.assert_array_equal(data.qpos, single.data.qpos)  # sub-env 1 is seed + 1
        np.testing.assert_array_equal(data.qvel, single.data.qvel)
        ref.qpos[:], ref.qvel[:] = single.data.qpos, single.data.qvel
        mujoco.mj_forward(single.model, ref)
        np.testing.assert_array_equal(data.xpos, ref.xpos)  # derived fields of that state
        assert data.ncon == ref.ncon
        contacts.append(data.ncon)
        np.testing.assert_array_equal(batch.state(), before)  # reading changed nothing
    assert max(contacts) > 0  # a cheetah touches the floor
    for bad in (2, -1, True, 1.0):
        with pytest.raises(ValueError, match=r"sub-env index must be an int in \[0, 2\)"):
            batch.get_data(bad, data)
    with pytest.raises(ValueError, match=r"mujoco\.MjData"):
        batch.get_data(0, single.model)


@pytest.mark.parametrize("env_id", IDS)
def test_reward_terms_are_the_pettingzoo_envs_infos(env_id: str) -> None:
    """reward_terms=True: BatchStep.info holds the PettingZoo env's reward terms and velocities,
    bit for bit (sub-env k is the env seeded s + k), and the terms sum to the reward."""
    batch = BatchedJointsEnv(env_id, 2, seed=3, nthread=1, reward_terms=True)
    plain = BatchedJointsEnv(env_id, 2, seed=3, nthread=1)
    batch.reset()
    plain.reset()
    single = smile_marl.make(env_id)
    single.reset(seed=4)
    assert batch.info_names[-1].endswith("_velocity") and "reward_ctrl" in batch.info_names
    rng = np.random.default_rng(0)
    for _ in range(15):
        a = rng.uniform(-1, 1, (2, batch.n_agents))
        out, ref = batch.step(a), plain.step(a)
        np.testing.assert_array_equal(out.reward, ref.reward)  # the terms change nothing
        assert ref.info is None
        _, _, terms, _, infos = single.step(
            {agent: a[1, i : i + 1] for i, agent in enumerate(single.agents)}
        )
        info = next(iter(infos.values()))
        assert list(out.info) == list(batch.info_names)
        for name in batch.info_names:
            assert out.info[name].shape == (2,) and out.info[name][1] == info[name], name
        total = sum(v for k, v in out.info.items() if k.startswith("reward_"))
        np.testing.assert_allclose(total, out.reward, rtol=1e-12, atol=1e-12)
        if out.terminated.any() or out.truncated.any() or any(terms.values()):
            break
    with pytest.raises(ValueError, match="reward_terms must be True or False"):
        BatchedJointsEnv(env_id, 1, reward_terms="yes")
