"""IDs in PettingZoo's own registry, smile_marl.make, and the generated swimmer."""

from __future__ import annotations

import pettingzoo
import pytest

import smile_marl
from smile_marl.envs.joints_env import JointsEnv

EXPECTED = [
    "smile/SwimmerJoints-v0",
    "smile/HopperJoints-v0",
    "smile/Walker2dJoints-v0",
    "smile/HalfCheetahJoints-v0",
    "smile/AntJoints-v0",
    "smile/HumanoidJoints-v0",
    "smile/ManySegmentSwimmerJoints-v0",
    "smile/CustomJoints-v0",
]
N_AGENTS = {
    "Swimmer": 2,
    "Hopper": 3,
    "Walker2d": 6,
    "HalfCheetah": 6,
    "Ant": 8,
    "Humanoid": 17,
    "ManySegmentSwimmer": 9,
    "Custom": 4,  # the crawler, its default xml_file
}


def test_registered_ids() -> None:
    assert smile_marl.registered_ids() == EXPECTED


@pytest.mark.parametrize("env_id", EXPECTED)
def test_pettingzoo_make_parallel_and_aec(env_id: str) -> None:
    par = pettingzoo.make("parallel", env_id)
    assert isinstance(par, pettingzoo.ParallelEnv) and isinstance(par, JointsEnv)
    assert par.max_cycles == 1000
    assert len(par.possible_agents) == N_AGENTS[par.robot.name]
    assert par.possible_agents == [f"joint_{i}" for i in range(len(par.possible_agents))]
    aec = pettingzoo.make("aec", env_id, max_cycles=10)
    assert isinstance(aec, pettingzoo.AECEnv)
    assert aec.unwrapped.max_cycles == 10


def test_pettingzoo_make_passes_kwargs() -> None:
    env = pettingzoo.make(
        "parallel", "smile/HalfCheetahJoints-v0", max_cycles=5, ctrl_cost_weight=0.0
    )
    assert env.max_cycles == 5 and env.robot.params["ctrl_cost_weight"] == 0.0


def test_unknown_id_lists_the_registered_ids() -> None:
    with pytest.raises(ValueError) as err:
        smile_marl.make("smile/CheetahJoints-v0")
    for env_id in EXPECTED:
        assert env_id in str(err.value)


@pytest.mark.parametrize("n_segments", [2, 7, 41])
def test_many_segment_swimmer_has_n_minus_one_agents(n_segments: int) -> None:
    env = smile_marl.make("smile/ManySegmentSwimmerJoints-v0", n_segments=n_segments)
    assert len(env.possible_agents) == n_segments - 1
    obs, _ = env.reset(seed=0)
    obs, _rew, *_ = env.step({a: env.action_space(a).sample() for a in env.agents})
    assert all(o.shape == (6,) for o in obs.values())
    adj = env.decomposition.adjacency
    assert adj.sum() == 2 * (n_segments - 2)  # a chain


@pytest.mark.parametrize("bad", [1, 0, 2.5, "4"])
def test_many_segment_swimmer_rejects_bad_n_segments(bad) -> None:
    with pytest.raises(ValueError, match="n_segments must be an int >= 2"):
        smile_marl.make("smile/ManySegmentSwimmerJoints-v0", n_segments=bad)


@pytest.mark.integration
def test_the_shipped_robots_leave_no_mujoco_log_and_print_no_deprecation(tmp_path) -> None:
    import subprocess
    import sys

    code = (
        "import smile_marl\n"
        "for env_id in smile_marl.registered_ids():\n"
        "    smile_marl.make(env_id).reset(seed=0)\n"
    )
    out = subprocess.run(
        [sys.executable, "-P", "-c", code], cwd=tmp_path, capture_output=True, text=True,
        timeout=300,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    assert "settotalmass" not in out.stdout + out.stderr
    assert list(tmp_path.iterdir()) == []  # no MUJOCO_LOG.TXT in the cwd


@pytest.mark.integration
def test_spec_tables_runs_as_a_module() -> None:
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-P", "-m", "smile_marl.envs.spec_tables", "smile/HalfCheetahJoints-v0"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    assert "| Argument | Default |" in out.stdout and "| `forward_reward_weight` |" in out.stdout
