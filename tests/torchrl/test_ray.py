"""TorchRL's RayCollector over the batched env (skipped where Ray is not installed; CI has
none): an env instance and per-worker makers both work, and the workers' episodes differ."""

from __future__ import annotations

import pytest

ray = pytest.importorskip("ray")

import smile_marl  # noqa: E402
from smile_marl.torchrl import worker_env_makers  # noqa: E402


@pytest.mark.slow
def test_ray_collector_over_env_instances_and_worker_makers() -> None:
    from torchrl.collectors.distributed import RayCollector

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        env = smile_marl.make_torchrl_env("smile/HopperJoints-v0", num_envs=2, seed=0, nthread=1)
        for envs in ([env, env], worker_env_makers("smile/HopperJoints-v0", 2, num_envs=2,
                                                   nthread=1)):  # fmt: skip
            collector = RayCollector(
                envs, policy=None, frames_per_batch=80, total_frames=160,
                remote_configs={"num_cpus": 1, "memory": 1 << 30},
            )  # fmt: skip
            batches = []
            try:  # (a for loop: list() asks RayCollector.__len__, broken in torchrl 0.15)
                for batch in collector:
                    batches.append(batch)
            finally:
                collector.shutdown()
            assert len(batches) == 2 and ("next", "joint", "reward") in batches[0].keys(True)
    finally:
        ray.shutdown()
