"""``smile-train -m`` with Hydra's launchers: one run dir per job (the job's sweep subdir), no
clobbering, the jobs' logs beside them."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.tiny import tiny_settings

pytestmark = pytest.mark.torchrl

TINY = ["env=hopper", "doi=none", "progress=false",
        *tiny_settings(num_envs=2, frames_per_batch=256, minibatch_size=128, epochs=1,
                       eval_episodes=1, max_cycles=50, total_frames=512,
                       checkpoint_every=None)]  # fmt: skip


def _train(*args: str, cwd: Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    exe = Path(sys.executable).with_name("smile-train")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "smile_marl.algos.train"]
    return subprocess.run([*cmd, *args, *TINY], capture_output=True, text=True, cwd=cwd,
                          timeout=600, env=env)  # fmt: skip


def _sweep(cwd: Path) -> Path:
    (sweep,) = (cwd / "multirun").glob("*/*")
    return sweep


@pytest.mark.integration
def test_parallel_jobs_of_one_seed_get_a_run_dir_each(tmp_path) -> None:
    pytest.importorskip("hydra_plugins.hydra_joblib_launcher")
    out = _train("-m", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2",
                 "algo.lr=0.001,0.0003", cwd=tmp_path)  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    sweep = _sweep(tmp_path)
    assert (sweep / "multirun.yaml").is_file()
    lrs = {}
    for job in ("0", "1"):
        assert json.loads((sweep / job / "eval.json").read_text())["frames"] == 512
        lrs[job] = [ln for ln in (sweep / job / "config.yaml").read_text().splitlines()
                    if ln.strip().startswith("lr:")]  # fmt: skip
    assert lrs["0"] != lrs["1"]  # each job's own settings in its own dir
    assert not (tmp_path / "runs").exists()


@pytest.mark.integration
def test_submitit_jobs_train_in_their_sweep_subdirs_with_their_logs(tmp_path) -> None:
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    out = _train("-m", "hydra/launcher=submitit_local", "hydra.launcher.timeout_min=10",
                 "seed=3,4", cwd=tmp_path)  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    sweep = _sweep(tmp_path)
    for job, seed in (("0", 3), ("1", 4)):
        assert json.loads((sweep / job / "eval.json").read_text())["seed"] == seed
    logs = sorted((sweep / ".submitit").glob("*/*_log.out"))
    assert len(logs) == 2 and all("final evaluation return" in p.read_text() for p in logs)


@pytest.mark.integration
def test_a_multirun_into_one_run_dir_clobbers_nothing(tmp_path) -> None:
    out = _train("-m", "seed=0,1", f"run_dir={tmp_path / 'one'}", cwd=tmp_path)
    assert out.returncode != 0
    assert "already holds a run" in out.stderr
    saved = json.loads((tmp_path / "one" / "eval.json").read_text())
    assert saved["seed"] == 0  # the first job's run, untouched


@pytest.mark.integration
@pytest.mark.slow
def test_hydras_ray_launcher_runs_each_job_in_its_sweep_subdir(tmp_path) -> None:
    """hydra-ray-launcher 1.2.2 pins cloudpickle<3 (a downgrade of what torchrl and Ray
    install) but runs with today's: installed without its dependencies, on PYTHONPATH only."""
    pytest.importorskip("ray")
    plugin = tmp_path / "plugin"
    pip = subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(plugin),
         "hydra-ray-launcher==1.2.2"], capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert pip.returncode == 0, f"pip could not install hydra-ray-launcher: {pip.stderr[-2000:]}"
    out = _train("-m", "hydra/launcher=ray", "+hydra.launcher.ray.init.num_cpus=2",
                 "+hydra.launcher.ray.init.include_dashboard=false", "seed=3,4", cwd=tmp_path,
                 env={**os.environ, "PYTHONPATH": str(plugin)})  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    sweep = _sweep(tmp_path)
    for job, seed in (("0", 3), ("1", 4)):
        assert json.loads((sweep / job / "eval.json").read_text())["seed"] == seed
    # each job's output reaches the sweep's own stdout, prefixed by its Ray worker
    said = out.stdout + out.stderr
    assert said.count("final evaluation return") == 2 and "_run_job pid=" in said
