"""A non-editable install trains: the Hydra configs ship inside the package (package data)."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from tests.tiny import tiny_settings

pytestmark = pytest.mark.torchrl

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.integration
def test_the_wheel_holds_the_configs_and_trains_from_another_folder(tmp_path: Path) -> None:
    pytest.importorskip("setuptools", minversion="70.1")  # builds wheels on its own
    wheels = tmp_path / "wheels"
    build = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
         "-w", str(wheels), str(REPO)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert build.returncode == 0, build.stderr[-2000:]
    (wheel,) = wheels.glob("smile_marl-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for cfg in ("config.yaml", "algo/ppo.yaml", "doi/apodt.yaml", "env/halfcheetah.yaml",
                "grid/paper.yml", "grid/study_methods.yml"):  # fmt: skip
        assert f"smile_marl/configs/{cfg}" in names, cfg
    assert "smile_marl/integrations/benchmarl_tasks/halfcheetah_joints.yaml" in names
    assert "smile_marl/envs/assets/crawler.xml" in names  # smile/CustomJoints-v0's default
    site = tmp_path / "site"
    install = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site),
         str(wheel)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert install.returncode == 0, install.stderr[-2000:]
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {**os.environ, "PYTHONPATH": str(site)}  # the installed copy, not this checkout
    where = subprocess.run(
        [sys.executable, "-c", "import smile_marl; print(smile_marl.__file__)"],
        cwd=work, capture_output=True, text=True, env=env, timeout=120,
    )  # fmt: skip
    assert where.stdout.strip().startswith(str(site)), where.stdout
    tiny = [*tiny_settings(num_envs=2, frames_per_batch=256, minibatch_size=128, epochs=1,
                           eval_episodes=1, max_cycles=50, total_frames=512,
                           checkpoint_every=None),
            "env=hopper", "doi=none", "progress=false", "run_dir=run"]  # fmt: skip
    out = subprocess.run(
        [sys.executable, "-m", "smile_marl.algos.train", *tiny],
        cwd=work, capture_output=True, text=True, env=env, timeout=600,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    assert "final evaluation return" in out.stdout and (work / "run" / "eval.json").exists()
