"""The batched TorchRL env: specs, identity, partial resets, collectors, transforms, bad input."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("torchrl")

import torch
from tensordict import TensorDict
from torchrl.collectors import Collector, MultiSyncCollector
from torchrl.envs import Compose, ObservationNorm, RewardSum, TransformedEnv, VecNorm
from torchrl.envs.utils import check_env_specs

import smile_marl
from tests.torchrl.helpers import assert_steps_match

pytestmark = pytest.mark.torchrl
IDS = smile_marl.registered_ids()


@pytest.mark.parametrize("env_id", IDS)
def test_check_env_specs_and_keys_for_every_robot(env_id: str) -> None:
    kwargs = {"n_segments": 25} if "ManySegment" in env_id else {}
    env = smile_marl.make_torchrl_env(env_id, num_envs=3, seed=0, **kwargs)
    check_env_specs(env)
    td = env.rollout(4)
    n, d = len(env.agent_names), env.layout.obs_dim
    assert td["joint", "observation"].shape == (3, 4, n, d)
    assert td["joint", "action"].shape == (3, 4, n, 1)
    assert td["next", "joint", "reward"].shape == (3, 4, n, 1)
    for key in ("done", "terminated", "truncated"):
        assert td["next", "joint", key].shape == (3, 4, n, 1)
        assert td["next", key].shape == (3, 4, 1)
    assert td["next", "state"].shape == (3, 4, env.layout.state_dim)
    assert td["next", "episode_length"].dtype == torch.int64


@pytest.mark.parametrize("num_envs", [1, 4])
def test_sub_env_k_is_the_pettingzoo_env_seeded_s_plus_k(num_envs: int) -> None:
    seed = 11
    env = smile_marl.make_torchrl_env("smile/Walker2dJoints-v0", num_envs=num_envs, seed=seed)
    refs = [smile_marl.make("smile/Walker2dJoints-v0") for _ in range(num_envs)]
    td = env.reset()
    for k, ref in enumerate(refs):
        o, _ = ref.reset(seed=seed + k)
        want = np.stack([o[a] for a in ref.possible_agents])
        np.testing.assert_array_equal(td["joint", "observation"][k].numpy(), want)
    gen = torch.Generator().manual_seed(0)
    for _ in range(10):
        action = torch.rand(num_envs, 6, 1, generator=gen) * 2 - 1
        td.set(("joint", "action"), action)
        out = env.step(td)["next"]
        for k, ref in enumerate(refs):
            o, r, *_ = ref.step(
                {a: action[k, i].numpy() for i, a in enumerate(ref.possible_agents)}
            )
            want = np.stack([o[a] for a in ref.possible_agents])
            np.testing.assert_array_equal(out["joint", "observation"][k].numpy(), want)
            assert out["joint", "reward"][k, 0, 0].item() == pytest.approx(r["joint_0"], rel=1e-6)
        if out["done"].any():
            break
        td = out


def test_partial_reset_with_the_reset_mask() -> None:
    env = smile_marl.make_torchrl_env("smile/HalfCheetahJoints-v0", num_envs=4, seed=0)
    td = env.reset()
    td.set(("joint", "action"), torch.full((4, 6, 1), 0.7))
    for _ in range(3):
        td = env.step(td)["next"].set(("joint", "action"), torch.full((4, 6, 1), 0.7))
    before = td["state"].clone()
    # As collectors do: the current data, with a "_reset" mask (TorchRL keeps the non-reset
    # sub-envs' entries from it).
    mask = torch.tensor([[True], [False], [False], [True]])
    out = env.reset(td.clone().set("_reset", mask))
    torch.testing.assert_close(out["state"][1:3], before[1:3])
    assert not torch.allclose(out["state"][0], before[0])
    assert out["episode_length"][[0, 3]].eq(0).all() and out["episode_length"][1].item() == 3
    np.testing.assert_array_equal(env.engine._steps, [0, 3, 3, 0])  # the engine agrees
    group_mask = torch.zeros(4, 6, 1, dtype=torch.bool)
    group_mask[2] = True
    out2 = env.reset(out.clone().set(("joint", "_reset"), group_mask))
    assert not torch.allclose(out2["state"][2], out["state"][2])
    torch.testing.assert_close(out2["state"][1], out["state"][1])
    np.testing.assert_array_equal(env.engine._steps, [0, 3, 0, 0])


def test_finished_sub_envs_reset_on_their_own_in_a_rollout() -> None:
    env = smile_marl.make_torchrl_env(
        "smile/HalfCheetahJoints-v0", num_envs=2, seed=0, max_cycles=5
    )
    td = env.rollout(12, break_when_any_done=False)
    lengths = td["next", "episode_length"][0, :, 0].tolist()
    assert lengths == [1, 2, 3, 4, 5, 1, 2, 3, 4, 5, 1, 2]
    assert td["next", "truncated"][0, 4].item() and not td["next", "truncated"][0, 5].item()


def test_collector_round_trip() -> None:
    env = smile_marl.make_torchrl_env("smile/HalfCheetahJoints-v0", num_envs=4, seed=0)
    collector = Collector(env, policy=None, frames_per_batch=64, total_frames=192)
    batches = list(collector)
    collector.shutdown()
    assert len(batches) == 3
    assert batches[0]["joint", "observation"].shape == (4, 16, 6, 7)
    assert batches[0]["next", "joint", "reward"].shape == (4, 16, 6, 1)


def _make_env():
    return smile_marl.make_torchrl_env("smile/HopperJoints-v0", num_envs=2, seed=0)


def test_multi_sync_collector() -> None:
    collector = MultiSyncCollector(
        [_make_env, _make_env], policy=None, frames_per_batch=40, total_frames=80
    )
    try:
        batches = list(collector)
    finally:
        collector.shutdown()
    assert len(batches) == 2
    assert batches[0]["next", "joint", "reward"].shape[-2:] == (3, 1)


def test_transforms_on_the_joint_group() -> None:
    base = smile_marl.make_torchrl_env("smile/HalfCheetahJoints-v0", num_envs=4, seed=0)
    env = TransformedEnv(
        base,
        Compose(
            ObservationNorm(in_keys=[("joint", "observation")], loc=0.0, scale=2.0),
            VecNorm(in_keys=[("joint", "observation")], decay=0.99),
            RewardSum(
                in_keys=[("joint", "reward")],
                out_keys=[("joint", "episode_reward")],
                reset_keys=["_reset"] * 1,
            ),
        ),
    )
    check_env_specs(env)
    td = env.rollout(20)
    assert td["next", "joint", "episode_reward"].shape == (4, 20, 6, 1)
    obs = td["next", "joint", "observation"]
    assert torch.isfinite(obs).all() and obs.abs().mean() < 10


@pytest.mark.parametrize(
    ("action", "match"),
    [
        (torch.zeros(4, 5, 1), r"must have shape \(4, 6, 1\)"),
        (torch.zeros(4, 6, 1, dtype=torch.int64), "must be floating point"),
    ],
)
def test_bad_actions(action, match) -> None:
    env = smile_marl.make_torchrl_env("smile/HalfCheetahJoints-v0", num_envs=4, seed=0)
    env.reset()
    before = env.engine.state()
    td = TensorDict({("joint", "action"): action}, batch_size=[4])
    with pytest.raises(ValueError, match=match):
        env.step(td)
    np.testing.assert_array_equal(env.engine.state(), before)


def test_missing_action_is_a_clear_error_on_both_paths() -> None:
    env = smile_marl.make_torchrl_env("smile/HalfCheetahJoints-v0", num_envs=2, seed=0)
    td = env.reset()
    before = env.engine.state()
    with pytest.raises(ValueError, match=r"has no \('joint', 'action'\)"):
        env.step_and_maybe_reset(td.clone())  # the fused path
    with pytest.raises(ValueError, match=r"has no \('joint', 'action'\)"):
        env.step(td.clone())  # TorchRL's generic path
    np.testing.assert_array_equal(env.engine.state(), before)


def test_nan_action_names_sub_env_and_agent_and_nothing_steps() -> None:
    env = smile_marl.make_torchrl_env("smile/HalfCheetahJoints-v0", num_envs=4, seed=0)
    td = env.reset()
    before = env.engine.state()
    action = torch.zeros(4, 6, 1)
    action[3, 1, 0] = float("nan")
    td.set(("joint", "action"), action)
    with pytest.raises(ValueError, match=r"sub-env 3, agent 'joint_1'"):
        env.step(td)
    np.testing.assert_array_equal(env.engine.state(), before)


def test_unstable_sub_env_is_flagged_and_reset_alone() -> None:
    env = smile_marl.make_torchrl_env("smile/HalfCheetahJoints-v0", num_envs=3, seed=0)
    td = env.reset()
    td.set(("joint", "action"), torch.zeros(3, 6, 1))
    env.engine.fields.qvel[0] = 1e12
    td, td_next = env.step_and_maybe_reset(td)
    assert td["next", "unstable"][:, 0].tolist() == [True, False, False]
    assert td["next", "truncated"][:, 0].tolist() == [True, False, False]
    assert td_next["episode_length"][:, 0].tolist() == [0, 1, 1]  # only sub-env 0 restarted


def test_device_argument_moves_outputs() -> None:
    env = smile_marl.make_torchrl_env("smile/HopperJoints-v0", num_envs=2, seed=0, device="cpu")
    assert env.rollout(2)["joint", "observation"].device.type == "cpu"


def test_step_output_is_complete_without_torchrls_generic_completion() -> None:
    env = smile_marl.make_torchrl_env("smile/AntJoints-v0", num_envs=2, seed=0)
    td = env.reset()
    td.set(("joint", "action"), env.full_action_spec["joint", "action"].rand())
    out = env._step(td)
    completed = EnvBase_step_proc(env, out.clone())
    assert set(out.keys(True, True)) == set(completed.keys(True, True))
    for key in completed.keys(True, True):
        assert out[key].shape == completed[key].shape, key
        assert out[key].dtype == completed[key].dtype, key
    env.run_type_checks = True
    check_env_specs(env)


def EnvBase_step_proc(env, td):
    from torchrl.envs import EnvBase

    return EnvBase._step_proc_data(env, td)


def test_robot_view_is_gymnasium_v5_as_one_agent() -> None:
    import gymnasium as gym

    env = smile_marl.make_torchrl_env("smile/HopperJoints-v0", num_envs=2, seed=3, view="robot")
    assert env.group_map == {"robot": ["robot_0"]}
    assert env.full_action_spec["robot", "action"].shape == (2, 1, 3)
    ref = gym.make("Hopper-v5")
    td = env.reset()
    obs, _ = ref.reset(seed=3)
    np.testing.assert_array_equal(td["robot", "observation"][0, 0].numpy(), obs.astype(np.float32))
    gen = torch.Generator().manual_seed(0)
    for _ in range(20):
        action = torch.rand(2, 1, 3, generator=gen) * 2 - 1
        td.set(("robot", "action"), action)
        out = env.step(td)["next"]
        obs, r, term, trunc, _ = ref.step(action[0, 0].numpy())
        np.testing.assert_array_equal(
            out["robot", "observation"][0, 0].numpy(), obs.astype(np.float32)
        )
        assert out["robot", "reward"][0, 0, 0].item() == pytest.approx(r, rel=1e-6)
        if term or trunc:
            break
        td = out
    check_env_specs(smile_marl.make_torchrl_env("smile/AntJoints-v0", num_envs=2, view="robot"))
    with pytest.raises(ValueError, match="view must be one of"):
        smile_marl.make_torchrl_env("smile/HopperJoints-v0", view="agents")


def _generic_step_and_maybe_reset(env, td):
    from torchrl.envs import EnvBase

    return EnvBase._step_and_maybe_reset(env, td)


@pytest.mark.parametrize(
    ("env_id", "view"),
    [("smile/HopperJoints-v0", "joints"), ("smile/HalfCheetahJoints-v0", "robot")],
)
def test_fused_step_and_maybe_reset_equals_torchrls_generic_path(env_id, view) -> None:
    """Two envs, same seed and actions: the fused path and EnvBase's generic step + step_mdp +
    maybe_reset give the same keys, shapes, dtypes and values, step after step, across the
    truncations (max_cycles) and Hopper's terminations, with policy outputs in the root."""
    fast, ref = (
        smile_marl.make_torchrl_env(env_id, num_envs=3, seed=4, max_cycles=7, view=view)
        for _ in range(2)
    )
    ended = assert_steps_match(
        fast,
        ref,
        group=fast.group,
        generic_step=_generic_step_and_maybe_reset,
        gate="_fast_step_ok",
        scale=1.5,
    )
    assert ended >= 3 * 5  # every sub-env ended several episodes, so resets were compared


def test_fused_step_falls_back_where_it_could_differ() -> None:
    env = smile_marl.make_torchrl_env("smile/HopperJoints-v0", num_envs=2, seed=0)
    td = env.reset()
    assert env._fast_step_ok(td)
    assert not env._fast_step_ok(td.clone().set("next", td.clone()))  # a preset "next"
    assert not env._fast_step_ok(td.clone().set("_step", torch.ones(2, dtype=torch.bool)))
    assert not env._fast_step_ok(td[:1])  # another batch size: the generic error
    env.run_type_checks = True
    assert not env._fast_step_ok(td)
    env.run_type_checks = False
    with pytest.raises(ValueError, match="must have shape"):
        env.step_and_maybe_reset(td.set(("joint", "action"), torch.zeros(2, 3, 2)))
    assert env.engine.episode_stats()[1].tolist() == [0, 0]  # nothing was stepped


def _roll(env, td, actions):
    out = []
    for a in actions:
        td = td.clone()
        td.update(a)
        td, nxt = env.step_and_maybe_reset(td)
        out.append(td["next"].clone())
        td = nxt
    return out, td


def _continue_pickled(payload: bytes, td: TensorDict, actions: list) -> list:
    import pickle

    return _roll(pickle.loads(payload), td, actions)[0]


def test_an_env_pickles_and_its_copy_continues_bit_for_bit() -> None:
    """pickle (as a collector's or Ray's worker receives it) and deepcopy rebuild the env from
    its arguments and continue from its simulation state, episode ends and resets included,
    also in a freshly spawned process."""
    import copy
    import multiprocessing
    import pickle

    env = smile_marl.make_torchrl_env("smile/HopperJoints-v0", num_envs=3, seed=5, nthread=1)
    torch.manual_seed(0)
    actions = [env.full_action_spec.rand() for _ in range(90)]
    _, td = _roll(env, env.reset(), actions[:30])
    payload = pickle.dumps(env)
    copies = [pickle.loads(payload), copy.deepcopy(env)]
    ref, _ = _roll(env, td.clone(), actions[30:])
    assert any(bool(step["done"].any()) for step in ref)  # episodes end and reset on the way
    for other in copies:
        got, _ = _roll(other, td.clone(), actions[30:])
        assert all((a == b).all() for a, b in zip(ref, got))
    assert copies[0].engine is not env.engine and copies[0].engine.nthread == 1
    with multiprocessing.get_context("spawn").Pool(1) as pool:
        spawned = pool.apply(_continue_pickled, (payload, td.clone(), actions[30:]))
    assert all((a == b).all() for a, b in zip(ref, spawned))


@pytest.mark.parametrize("env_id", ["smile/HopperJoints-v0", "smile/AntJoints-v0"])
def test_reward_terms_in_the_torchrl_env(env_id: str) -> None:
    """reward_terms=True: ("info", term) entries that pass check_env_specs, equal the engine's
    terms (float32), sum to the team reward, are 0 at a reset, ride to the next root as
    observations do, and keep the fused path equal to TorchRL's generic one."""
    env = smile_marl.make_torchrl_env(env_id, num_envs=3, seed=4, max_cycles=7, reward_terms=True)
    check_env_specs(env)
    names = env.engine.info_names
    assert set(env.full_observation_spec["info"].keys()) == set(names)
    td = env.reset()
    assert all(float(td["info", k].abs().sum()) == 0.0 for k in names)
    td.update(env.full_action_spec.rand())
    td, _ = env.step_and_maybe_reset(td)
    step = td["next"]
    total = sum(step["info", k] for k in names if k.startswith("reward_"))
    torch.testing.assert_close(total, step["joint", "reward"][:, 0], rtol=1e-5, atol=1e-5)
    assert "x_velocity" in names and step["info", "x_velocity"].abs().sum() > 0
    fast, ref = (
        smile_marl.make_torchrl_env(env_id, num_envs=3, seed=4, max_cycles=7, reward_terms=True)
        for _ in range(2)
    )
    ended = assert_steps_match(
        fast, ref, group="joint", generic_step=_generic_step_and_maybe_reset,
        gate="_fast_step_ok", scale=1.5,
    )  # fmt: skip
    assert ended >= 3
    plain = smile_marl.make_torchrl_env(env_id, num_envs=3, seed=4, max_cycles=7)
    assert "info" not in plain.full_observation_spec.keys()  # off by default: nothing added


def test_worker_env_makers_give_each_worker_its_own_seed_range() -> None:
    """Worker k's sub-env j is the PettingZoo env seeded seed + k * num_envs + j: two workers
    never collect the same episodes; the makers pickle (they cross process boundaries)."""
    import pickle

    from smile_marl.torchrl import worker_env_makers

    makers = worker_env_makers("smile/HopperJoints-v0", 2, num_envs=3, seed=10, nthread=1)
    makers = [pickle.loads(pickle.dumps(m)) for m in makers]
    envs = [m() for m in makers]
    first = [env.reset()["state"] for env in envs]
    assert not any(torch.equal(first[0][j], first[1][i]) for i in range(3) for j in range(3))
    single = smile_marl.make("smile/HopperJoints-v0")
    for k, j in ((0, 0), (1, 2)):
        single.reset(seed=10 + k * 3 + j)
        np.testing.assert_array_equal(first[k][j].numpy(), single.state().astype(np.float32))
    with pytest.raises(ValueError, match="workers must be a positive int"):
        worker_env_makers("smile/HopperJoints-v0", 0)
    with pytest.raises(ValueError, match="seed must be a non-negative int"):
        worker_env_makers("smile/HopperJoints-v0", 2, seed=-1)


def test_multi_sync_collector_workers_collect_different_episodes() -> None:
    from smile_marl.torchrl import worker_env_makers

    makers = worker_env_makers("smile/HopperJoints-v0", 2, num_envs=2, seed=0, nthread=1)
    collector = MultiSyncCollector(makers, policy=None, frames_per_batch=40, total_frames=40)
    try:
        (batch,) = list(collector)
    finally:
        collector.shutdown()
    first = batch[..., 0]["state"].reshape(-1, batch["state"].shape[-1])  # each sub-env's start
    assert len({tuple(row.tolist()) for row in first}) == first.shape[0]  # four different starts
