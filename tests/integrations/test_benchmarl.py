"""BenchMARL on the smile envs (smile_marl.integrations.benchmarl).

BenchMARL 1.5.2 pins ``torchrl<0.12``, which cannot share a venv with the trainer's
``torchrl>=0.15``: the tests below run in a venv of their own, built by
:func:`test_benchmarl_in_its_own_venv` (``.venv-benchmarl`` in the repository, reused when it
holds the pinned versions) from ``pip install -e ".[torchrl]" benchmarl==1.5.2``. The venv sees
the running environment's packages *beneath* its own (a ``.pth`` line), so pip installs only
what BenchMARL pins differently (torchrl, tensordict, BenchMARL and theirs), which shadow the
outer ones, and torch, numpy and mujoco are shared instead of installed twice (a
multi-gigabyte torch wheel); pip never touches a package outside the venv.
"""

from __future__ import annotations

import csv
import math
import os
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
BENCHMARL = "benchmarl==1.5.2"
VENV = REPO / ".venv-benchmarl"


def _benchmarl():
    return pytest.importorskip("benchmarl", reason="BenchMARL runs in .venv-benchmarl")


def test_the_task_builds_the_batched_env_with_benchmarls_specs() -> None:
    _benchmarl()
    import torch
    from torchrl.envs.utils import check_env_specs

    from smile_marl.integrations.benchmarl import SmileTask

    task = SmileTask.HOPPER_JOINTS.get_from_yaml()
    env = task.get_env_fun(num_envs=3, continuous_actions=True, seed=0, device="cpu")()
    assert env.batch_size == torch.Size([3])  # vectorised: BenchMARL adds no SerialEnv
    check_env_specs(env)
    assert task.group_map(env) == {"joint": ["joint_0", "joint_1", "joint_2"]}
    assert list(task.observation_spec(env).keys(True, True)) == [("joint", "observation")]
    assert task.observation_spec(env)["joint", "observation"].shape == (3, 7)
    assert task.state_spec(env)["state"].dtype == torch.float32
    assert task.action_spec(env)["joint", "action"].shape == (3, 1)
    assert task.max_steps(env) == 1000 and not task.supports_discrete_actions()
    # seeded like make_torchrl_env: sub-env k is the PettingZoo env after reset(seed=0 + k)
    from smile_marl.torchrl import make_torchrl_env

    fresh = task.get_env_fun(num_envs=3, continuous_actions=True, seed=0, device="cpu")()
    ref = make_torchrl_env("smile/HopperJoints-v0", num_envs=3, seed=0)
    assert torch.equal(fresh.reset()["joint", "observation"], ref.reset()["joint", "observation"])


def test_a_bad_task_config_names_the_key() -> None:
    _benchmarl()
    from smile_marl.integrations.benchmarl import SmileTask

    with pytest.raises(ValueError, match=r"smile task env_id: expected one of \["):
        SmileTask.HOPPER_JOINTS.get_task(config={"env_id": "smile/Nope-v0"})
    with pytest.raises(ValueError, match=r"smile task max_steps: unknown key"):
        SmileTask.HOPPER_JOINTS.get_task(config={"env_id": "smile/HopperJoints-v0", "max_steps": 5})
    with pytest.raises(ValueError, match=r"smile task kwargs\.seed: set by BenchMARL"):
        SmileTask.HOPPER_JOINTS.get_task(
            config={"env_id": "smile/HopperJoints-v0", "kwargs": {"seed": 1}}
        )
    task = SmileTask.HOPPER_JOINTS.get_task(
        config={"env_id": "smile/HopperJoints-v0", "max_cycles": 50, "kwargs": {"view": "robot"}}
    )
    env = task.get_env_fun(num_envs=2, continuous_actions=True, seed=1, device="cpu")()
    assert task.group_map(env) == {"robot": ["robot_0"]} and task.max_steps(env) == 50


@pytest.mark.parametrize("algorithm", ["mappo", "ippo"])
def test_benchmarls_algorithm_trains_on_a_smile_task(algorithm: str, tmp_path: Path) -> None:
    _benchmarl()
    from smile_marl.integrations.benchmarl import main

    main(["--algorithm", algorithm, "--task", "hopper_joints", "--frames", "800",
          "--frames-per-batch", "400", "--envs", "4", "--minibatch-iters", "2",
          "--minibatch-size", "200", "--eval-every", "400", "--eval-episodes", "2",
          "--save-folder", str(tmp_path), "--loggers", "csv"])  # fmt: skip
    rewards = list(tmp_path.rglob("collection_reward_episode_reward_mean.csv"))
    assert rewards, sorted(p.name for p in tmp_path.rglob("*.csv"))
    rows = list(csv.reader(open(rewards[0])))
    assert len(rows) == 2 and all(math.isfinite(float(r[-1])) for r in rows)  # 2 iterations
    evals = list(tmp_path.rglob("eval_reward_episode_reward_mean.csv"))
    assert evals and all(math.isfinite(float(r[-1])) for r in csv.reader(open(evals[0])))


def _venv_ready() -> bool:
    py = VENV / "bin" / "python"
    if not py.exists():
        return False
    probe = subprocess.run(
        [str(py), "-c", "import benchmarl, torchrl, smile_marl; print(benchmarl.__version__)"],
        capture_output=True, text=True, cwd=REPO,
    )  # fmt: skip
    return probe.returncode == 0 and probe.stdout.strip() == BENCHMARL.split("==")[1]


@pytest.mark.integration
@pytest.mark.slow
def test_benchmarl_in_its_own_venv() -> None:
    """Build (or reuse) ``.venv-benchmarl`` with BenchMARL's pins and run the tests above in it."""
    try:
        import benchmarl  # noqa: F401
    except ImportError:
        pass
    else:
        pytest.skip("BenchMARL is installed here: the tests above ran in this venv")
    if not _venv_ready():
        subprocess.run([sys.executable, "-m", "venv", "--clear", str(VENV)], check=True)
        inner = subprocess.run(
            [str(VENV / "bin" / "python"), "-c",
             "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            capture_output=True, text=True, check=True,
        ).stdout.strip()  # fmt: skip
        outer = sysconfig.get_paths()["purelib"]  # this environment's packages, beneath
        (Path(inner) / "zz_outer_environment.pth").write_text(outer + "\n")
        install = subprocess.run(
            [str(VENV / "bin" / "pip"), "install", "-q", "-e", f"{REPO}[torchrl]", BENCHMARL,
             "pytest>=8,<10"],
            capture_output=True, text=True, timeout=1500,
        )  # fmt: skip
        assert install.returncode == 0, install.stderr[-3000:]
    versions = subprocess.run(
        [str(VENV / "bin" / "python"), "-c",
         "import benchmarl, torchrl, tensordict, torch; print(benchmarl.__version__, "
         "torchrl.__version__, tensordict.__version__, torch.__version__)"],
        capture_output=True, text=True, check=True,
    ).stdout.split()  # fmt: skip
    assert versions[0] == "1.5.2" and versions[1].startswith("0.11."), versions
    here = subprocess.run([sys.executable, "-c", "import torchrl; print(torchrl.__version__)"],
                          capture_output=True, text=True, check=True).stdout.strip()  # fmt: skip
    assert not here.startswith("0.11."), f"the install reached this environment: torchrl {here}"
    run = subprocess.run(
        [str(VENV / "bin" / "python"), "-m", "pytest", "-q", "-p", "no:cacheprovider",
         str(Path(__file__)), "-k", "not own_venv"],
        capture_output=True, text=True, cwd=REPO, timeout=1200,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )  # fmt: skip
    print(run.stdout[-3000:])
    assert run.returncode == 0, run.stdout[-4000:] + run.stderr[-2000:]
    assert "4 passed" in run.stdout, run.stdout[-2000:]
