"""TorchRL's RayCollector over the batched env (skipped where Ray is not installed; CI has
none): an env instance and per-worker makers both work; copies of one env instance run the same
episodes on every worker, while the makers' workers run episodes of their own seeds."""

from __future__ import annotations

import pytest

ray = pytest.importorskip("ray")

import torch  # noqa: E402

import smile_marl  # noqa: E402
from smile_marl.torchrl import worker_env_makers  # noqa: E402
from tests.tiny import tiny_settings  # noqa: E402


@pytest.mark.integration
@pytest.mark.slow
def test_ray_collector_over_env_instances_and_worker_makers() -> None:
    from torchrl.collectors.distributed import RayCollector

    def reset(seed: int) -> torch.Tensor:  # a local env's first observations
        env = smile_marl.make_torchrl_env("smile/HopperJoints-v0", num_envs=2, seed=seed)
        return env.reset()["joint", "observation"]

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        env = smile_marl.make_torchrl_env("smile/HopperJoints-v0", num_envs=2, seed=0, nthread=1)
        first = {}
        for kind, envs in (
            ("instances", [env, env]),
            ("makers", worker_env_makers("smile/HopperJoints-v0", 2, num_envs=2, nthread=1)),
        ):
            collector = RayCollector(
                envs, policy=None, frames_per_batch=80, total_frames=160, sync=True,
                remote_configs={"num_cpus": 1, "memory": 1 << 30},
            )  # fmt: skip
            batches = []
            try:  # (a for loop: list() asks RayCollector.__len__, broken in torchrl 0.15)
                for batch in collector:
                    batches.append(batch)
            finally:
                collector.shutdown()
            assert len(batches) == 2 and ("next", "joint", "reward") in batches[0].keys(True)
            assert batches[0].shape == (2, 2, 20)  # [workers, robots, steps]: both workers'
            first[kind] = batches[0]["joint", "observation"][:, :, 0]  # [worker, robot, n, obs]
        # copies of one instance: the same episodes on both workers (seeds 0 and 1 twice)
        assert torch.equal(first["instances"][0], first["instances"][1])
        assert torch.equal(first["instances"][0], reset(0))
        # the makers: worker k runs seeds 2k and 2k + 1, episodes of its own
        assert torch.equal(first["makers"][0], reset(0))
        assert torch.equal(first["makers"][1], reset(2))
        assert not torch.equal(first["makers"][0], first["makers"][1])
    finally:
        ray.shutdown()


FAILING_DOI = """
import os
from smile_marl import coordination

class FailsOnWorkers(coordination.METHODS["none"]):
    def coordinate(self, obs):
        if os.environ.get("DRIVER_PID") != str(os.getpid()):
            raise RuntimeError("this worker cannot coordinate")
        return super().coordinate(obs)

coordination.register("fails_on_workers", FailsOnWorkers)
"""


@pytest.mark.integration
def test_a_worker_that_fails_ends_the_run_at_once_with_its_error(tmp_path) -> None:
    """A worker whose policy raises (here: a DoI method of a plugin, on the workers only) ends
    smile-train in one line with the worker's error, instead of a collection waiting for good."""
    import os
    import subprocess
    import sys
    import time
    from pathlib import Path

    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "failing_doi.py").write_text(FAILING_DOI)
    (tmp_path / "configs" / "doi").mkdir(parents=True)
    (tmp_path / "configs" / "doi" / "fails_on_workers.yaml").write_text(
        "method: fails_on_workers\nkwargs: {}\n"
    )
    exe = Path(sys.executable).with_name("smile-train")
    args = [
        "plugins=[failing_doi]", f"hydra.searchpath=[file://{tmp_path / 'configs'}]",
        "doi=fails_on_workers", "env=hopper", "collector=ray", "collector.workers=1",
        *tiny_settings(epochs=1, checkpoint_every=None), "progress=false",
        f"run_dir={tmp_path / 'run'}",
    ]  # fmt: skip
    code = f"import os, sys; os.environ['DRIVER_PID'] = str(os.getpid()); os.execv({str(exe)!r}, [{str(exe)!r}, *sys.argv[1:]])"  # noqa: E501
    t0 = time.monotonic()
    out = subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=300,
        env={**os.environ, "PYTHONPATH": str(tmp_path / "pkg")}, cwd=tmp_path,
    )  # fmt: skip
    assert out.returncode == 2, out.stderr[-3000:]
    lines = [ln for ln in out.stderr.splitlines() if ln.startswith("smile-train:")]
    assert lines == [
        "smile-train: collector=ray: a worker failed while it was built: RuntimeError: this "
        "worker cannot coordinate"
    ], out.stderr[-3000:]
    assert time.monotonic() - t0 < 240
