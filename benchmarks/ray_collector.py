"""Frames/s of one run's collection: ``collector=ray`` (2 and 1 local Ray workers) against the
in-process collector (``collector=local``), on the default config (A-PODT, HalfCheetah, 16
robots, 4096 frames per batch) or the one given.

Each side collects with the trainer's own code path: the local side TorchRL's ``Collector``
over the normalised batched env (as ``run_on_policy``), the Ray sides
:class:`~smile_marl.algos.collectors.RayCollection` (weights pushed before every batch, the
batch reshaped and its ``next`` observations normalised). Per round each side collects
``--batches`` batches after one warm-up batch; sides take turns, round by round. Prints the
median seconds per batch, frames/s, the ratio to local, and the Ray overhead per batch (1 worker
minus local: the weight push, the batch's transfer, the reshape), all with 1 simulation thread
per process.

``--per-worker``: each worker steps as many robots as the local side (``algo.num_envs`` and
``algo.frames_per_batch`` times the workers), instead of the local side's robots split between
the workers: with the batch split, each worker still takes ``frames_per_batch / num_envs`` steps
per batch, and a step's cost is mostly per call, not per robot.

    python benchmarks/ray_collector.py [--rounds 3] [--batches 4] [--per-worker] [key=value ...]
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings
from collections.abc import Callable
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the benchmark imports the torch stack lazily
    from tensordict import TensorDictBase

    from smile_marl.algos.config import OnPolicySettings

warnings.filterwarnings("ignore")


def _settings(overrides: list[str]) -> OnPolicySettings:
    from hydra import compose, initialize_config_dir

    from smile_marl.algos.config import CONFIG_DIR, derive

    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
        return derive(compose("config", overrides=["threads=1", *overrides]))


def _local(s: OnPolicySettings) -> tuple[Callable[[], TensorDictBase], Callable[[], None]]:
    from torchrl.collectors import Collector

    from smile_marl.algos.build import build_modules, make_training_env

    env = make_training_env(s)
    policy = build_modules(s, env).policy
    collector = Collector(env, policy, frames_per_batch=s.frames_per_batch, total_frames=-1,
                          device="cpu", storing_device="cpu",
                          auto_register_policy_transforms=False)  # fmt: skip
    batches = iter(collector)
    return (lambda: next(batches)), collector.shutdown


def _ray(s: OnPolicySettings) -> tuple[Callable[[], TensorDictBase], Callable[[], None]]:
    from smile_marl.algos.build import build_modules, make_training_env
    from smile_marl.algos.collectors import RayCollection

    env = make_training_env(s)
    remote = RayCollection(s, env, build_modules(s, env).policy, start_frames=0)
    return remote.next_batch, remote.close


def main(argv: list[str] | None = None) -> None:
    import ray
    import torch

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--batches", type=int, default=4)
    ap.add_argument("--per-worker", action="store_true")
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    base = _settings(args.overrides)

    def ray_side(workers: int) -> list[str]:
        scale = workers if args.per_worker else 1
        return ["collector=ray", f"collector.workers={workers}",
                f"algo.num_envs={base.num_envs * scale}",
                f"algo.frames_per_batch={base.frames_per_batch * scale}"]  # fmt: skip

    sides = {
        "local": (_local, []),
        "ray, 2 workers": (_ray, ray_side(2)),
        "ray, 1 worker": (_ray, ray_side(1)),
    }
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    times: dict[str, list[float]] = {name: [] for name in sides}
    frames: dict[str, int] = {}
    try:
        for _ in range(args.rounds):
            for name, (build, extra) in sides.items():
                s = _settings([*args.overrides, *extra])
                frames[name] = s.frames_per_batch
                collect, close = build(s)
                try:
                    collect()  # warm-up: the workers start, the first batch
                    for _ in range(args.batches):
                        t0 = time.perf_counter()
                        collect()
                        times[name].append(time.perf_counter() - t0)
                finally:
                    close()
    finally:
        ray.shutdown()
    med = {name: statistics.median(t) for name, t in times.items()}
    fps = {name: frames[name] / t for name, t in med.items()}
    print(f"{args.rounds} rounds x {args.batches} batches per side")
    for name, t in med.items():
        print(f"  {name:15s} {frames[name]:6d} frames {t * 1000:8.1f} ms/batch  "
              f"{fps[name]:9,.0f} frames/s  {fps[name] / fps['local']:5.2f}x local")  # fmt: skip
    overhead = (med["ray, 1 worker"] - med["local"]) * 1000
    print(f"  Ray overhead per batch (1 worker - local): {overhead:.1f} ms")


if __name__ == "__main__":
    main()
