"""``obs_k`` (MaMuJoCo's ``agent_obsk``): each agent also sees the joints within k hops."""

from __future__ import annotations

import numpy as np
import pytest

import smile_marl
from smile_marl.envs.batched import BatchedJointsEnv

CHEETAH = "smile/HalfCheetahJoints-v0"


def test_obs_k_0_is_the_default_observation() -> None:
    a, b = smile_marl.make(CHEETAH), smile_marl.make(CHEETAH, obs_k=0)
    oa, _ = a.reset(seed=1)
    ob, _ = b.reset(seed=1)
    for agent in a.possible_agents:
        np.testing.assert_array_equal(oa[agent], ob[agent])
    assert not b.layout.pad_mask.any() and b.layout.neighbours == ((),) * 6


def test_obs_k_1_adds_the_neighbours_states_nearest_first_padded_at_the_end() -> None:
    env = smile_marl.make(CHEETAH, obs_k=1)
    lay = env.layout
    # bthigh-bshin-bfoot and fthigh-fshin-ffoot, the thighs joined through the torso
    assert lay.neighbours == ((1, 3), (0, 2), (1,), (0, 4), (3, 5), (4,))
    assert lay.local_dim == 6 and lay.global_dim == 5 and lay.obs_dim == 11
    assert lay.pad_mask.sum(1).tolist() == [0, 0, 2, 0, 0, 2]
    assert lay.observation_labels(2)[:6] == (
        "qpos:bfoot", "qvel:bfoot", "qpos:bshin", "qvel:bshin", "pad", "pad"
    )  # fmt: skip
    assert env.observation_space("joint_0").shape == (11,)
    obs, _ = env.reset(seed=0)
    state = env.state()
    for i, agent in enumerate(env.possible_agents):
        o = obs[agent]
        want = np.append(state, 0.0)[lay.obs_index[i]].astype(np.float32)
        np.testing.assert_array_equal(o, want)
        assert (o[: lay.local_dim][lay.pad_mask[i]] == 0).all()
    assert env.metadata["observation_layout"]["obs_k"] == 1


def test_obs_k_2_reaches_two_hops() -> None:
    env = smile_marl.make(CHEETAH, obs_k=2)
    assert env.layout.neighbours[2] == (1, 0)  # bfoot: bshin, then bthigh
    assert env.layout.neighbours[0] == (1, 3, 2, 4)
    assert env.layout.local_dim == 2 * 5  # the thighs see 4 others


def test_the_batched_and_torchrl_envs_follow_obs_k() -> None:
    batched = BatchedJointsEnv(CHEETAH, 3, seed=4, obs_k=1)
    refs = [smile_marl.make(CHEETAH, obs_k=1) for _ in range(3)]
    obs = batched.reset()
    rng = np.random.default_rng(0)
    for k, ref in enumerate(refs):
        o, _ = ref.reset(seed=4 + k)
        np.testing.assert_array_equal(obs[k], np.stack([o[a] for a in ref.possible_agents]))
    for _ in range(20):
        action = rng.uniform(-1, 1, (3, 6)).astype(np.float32)
        out = batched.step(action)
        for k, ref in enumerate(refs):
            o, *_ = ref.step({a: action[k, i : i + 1] for i, a in enumerate(ref.possible_agents)})
            np.testing.assert_array_equal(
                out.observation[k], np.stack([o[a] for a in ref.possible_agents])
            )
    pytest.importorskip("torchrl")
    from torchrl.envs.utils import check_env_specs

    env = smile_marl.make_torchrl_env(CHEETAH, num_envs=2, seed=0, obs_k=1)
    check_env_specs(env)
    assert env.reset()["joint", "observation"].shape == (2, 6, 11)


@pytest.mark.parametrize("bad", [-1, 1.5, True, "1"])
def test_a_bad_obs_k_names_it(bad) -> None:
    with pytest.raises(ValueError, match=r"obs_k must be an int >= 0"):
        smile_marl.make(CHEETAH, obs_k=bad)
