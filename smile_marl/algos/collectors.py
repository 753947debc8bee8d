"""``collector=ray``: an on-policy run's collection on Ray workers, learning in the trainer.

    smile-train collector=ray collector.workers=2                      # a local Ray for the run
    smile-train collector=ray collector.workers=8 collector.address=auto   # a running cluster

TorchRL's ``RayCollector`` (``sync=True``) runs ``workers`` remote ``Collector``\\ s; each steps
``algo.num_envs / workers`` robots for ``algo.frames_per_batch / workers`` frames per iteration,
and the trainer receives their batches stacked into the ``[num_envs, T]`` batch the local
collector gives (worker-major). Before each batch the trainer pushes its policy's weights (and
buffers: PODT's running graph, the observation statistics) to every worker.

**Seeds.** Worker ``k`` builds its env with seed ``seed + start + k * n`` (``n`` robots each;
``start`` the run's frames when the workers start: 0 on a fresh run) and seeds its torch RNG
with the same number, so no two workers, and no resumed run, collect the same episodes, and a
run collects the same batches each time it is run on the same versions.

**Observation normalisation.** The local collector normalises each step by running statistics
updated at that step. Workers cannot share those, so here the statistics are the trainer's,
frozen for the batch: the collecting policy normalises its input with them
(:class:`FrozenNorm`, a copy pushed with the weights), and after the batch the trainer
normalises the batch's ``next`` observations with the same statistics and then updates them
from the raw ``next`` observations. The statistics thus lag by one batch; results are not those
of ``collector=local`` (they never could be: other seeds per worker).

**Resume** restarts the workers (their episodes in flight are lost; the new workers' seeds
start at the run's frames) and takes up everything the trainer holds: policy, critic,
optimisers, statistics, RNGs.
"""

from __future__ import annotations

import dataclasses
import functools
import gc
from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase, TensorDictSequential

__all__ = ["FrozenNorm", "RayCollection", "worker_env"]


def _cause(err: BaseException) -> str:
    """The line of a Ray error's remote traceback that names the worker's own exception (the
    first of a chain: Ray may fail again while it stores the error)."""
    text = str(err).split("During handling of the above exception")[0]
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    named = [ln for ln in lines if ln.split(":")[0].endswith(("Error", "Exception"))]
    return (named or lines or [type(err).__name__])[-1][:300]


class FrozenNorm(TensorDictModuleBase):
    """Normalise ``in_keys`` in place with fixed statistics (a copy of a
    :class:`~smile_marl.torchrl.normalization.RunningNorm`'s, refreshed by :meth:`load_from`).

    Buffers ``mean_i``/``var_i`` travel with the policy's weights to the workers."""

    def __init__(self, norm: Any) -> None:
        super().__init__()
        self.in_keys = list(norm.in_keys)
        self.out_keys = list(norm.in_keys)
        self.clip, self.eps = norm.clip, norm.eps
        for i in range(len(self.in_keys)):
            self.register_buffer(f"mean_{i}", getattr(norm, f"mean_{i}").clone())
            self.register_buffer(f"var_{i}", getattr(norm, f"var_{i}").clone())

    def load_from(self, norm: Any) -> None:
        for i in range(len(self.in_keys)):
            getattr(self, f"mean_{i}").copy_(getattr(norm, f"mean_{i}"))
            getattr(self, f"var_{i}").copy_(getattr(norm, f"var_{i}"))

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        from smile_marl.torchrl.normalization import normalized

        for i, key in enumerate(self.in_keys):
            m, v = getattr(self, f"mean_{i}"), getattr(self, f"var_{i}")
            tensordict.set(key, normalized(tensordict.get(key), m, v, eps=self.eps, clip=self.clip))
        return tensordict


def worker_env(s: Any, num_envs: int, seed: int) -> Any:
    """On a worker: its torch RNG seeded with ``seed``, then its batched env (raw observations)."""
    from smile_marl.algos.build import make_batched_env

    torch.manual_seed(seed)
    torch.set_num_threads(s.collector.cpus_per_worker)
    threads = s.collector.cpus_per_worker
    return make_batched_env(dataclasses.replace(s, threads=threads), num_envs=num_envs, seed=seed)


class RayCollection:
    """The trainer's side of ``collector=ray`` (see the module): ``next_batch()`` gives the
    batch of the current policy, ``close()`` stops the workers (and a Ray started here)."""

    def __init__(self, s: Any, env: Any, policy: Any, *, start_frames: int) -> None:
        import ray
        from torchrl.collectors import Collector
        from torchrl.collectors.distributed import RayCollector
        from torchrl.envs import TransformedEnv

        c = s.collector
        self.norm = env.transform if isinstance(env, TransformedEnv) else None
        self.frozen = FrozenNorm(self.norm) if self.norm is not None else None
        self.policy = policy if self.frozen is None else TensorDictSequential(self.frozen, policy)
        self.started_ray = not ray.is_initialized()
        if self.started_ray:
            local = {"num_cpus": c.workers * c.cpus_per_worker} if c.address is None else {}
            ray.init(address=c.address, include_dashboard=False, log_to_driver=False, **local)
        n = s.num_envs // c.workers
        makers = [
            functools.partial(worker_env, s, n, s.seed + start_frames + k * n)
            for k in range(c.workers)
        ]
        failure = None
        try:
            self.collector = RayCollector(
                makers,
                policy=self.policy,
                frames_per_batch=s.frames_per_batch,
                total_frames=1 << 62,  # the trainer decides when to stop (-1 ends RayCollector)
                sync=True,
                collector_class=Collector,
                collector_kwargs=dict(
                    device="cpu", storing_device="cpu", auto_register_policy_transforms=False
                ),
                remote_configs=dict(num_cpus=c.cpus_per_worker, num_gpus=0, memory=1 << 30),
            )
        except Exception as err:  # noqa: BLE001 - a worker's env or policy raised while built
            failure = _cause(err)
        if failure is not None:  # out of the except: the half-built collector is gone (its
            gc.collect()  # __del__ kills its workers while Ray is still up, never after)
            if self.started_ray:
                ray.shutdown()
            raise ValueError(f"collector=ray: a worker failed while it was built: {failure}")
        self._batches = iter(self.collector)

    def next_batch(self) -> TensorDictBase:
        """Push the current weights (and statistics), collect, and return the ``[N, T]`` batch
        with its ``next`` observations normalised as its root ones; the statistics then take
        in the batch's raw ``next`` observations."""
        if self.frozen is not None:
            self.frozen.load_from(self.norm)
        # every time, the first too: a resume loads the checkpoint after the workers were built
        try:
            self.collector.update_policy_weights_()
            batch = next(self._batches)  # [W, n, T]
        except Exception as err:  # a worker died or raised: the run ends now, with its error
            self.close()
            raise ValueError(f"collector=ray: a worker failed: {_cause(err)}") from err
        batch = batch.reshape(-1, batch.shape[-1])
        if self.norm is not None:
            for i, key in enumerate(self.norm.in_keys):
                nxt = ("next", *((key,) if isinstance(key, str) else key))
                raw = batch.get(nxt)
                batch.set(nxt, self.norm.normalize(i, raw))
                self.norm.update(i, raw)
        return batch

    def close(self) -> None:
        import ray

        self.collector.shutdown()
        if self.started_ray:
            ray.shutdown()
