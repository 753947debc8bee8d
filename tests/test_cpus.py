"""The default thread count follows the CPUs the process may use (affinity, OMP_NUM_THREADS)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import pytest

from smile_marl.cpus import available_cpus

_PROBE = (
    "from smile_marl.cpus import available_cpus; "
    "from smile_marl.envs.batched import BatchedJointsEnv; "
    "e = BatchedJointsEnv('smile/HopperJoints-v0', 2, seed=0); "
    "print(available_cpus(), e.nthread)"
)


def _probe(prefix: list[str], env: dict[str, str]) -> list[int]:
    out = subprocess.run(
        [*prefix, sys.executable, "-c", _PROBE], capture_output=True, text=True, env=env,
        timeout=120,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    return [int(v) for v in out.stdout.split()]


def test_available_cpus_is_the_affinity_mask() -> None:
    if hasattr(os, "sched_getaffinity"):
        assert available_cpus() <= len(os.sched_getaffinity(0)) or "OMP_NUM_THREADS" in os.environ


@pytest.mark.integration
@pytest.mark.skipif(shutil.which("taskset") is None, reason="needs taskset (util-linux)")
def test_one_cpu_under_taskset_gives_one_thread() -> None:
    env = {k: v for k, v in os.environ.items() if k != "OMP_NUM_THREADS"}
    assert _probe(["taskset", "-c", "0"], env) == [1, 1]


@pytest.mark.integration
def test_omp_num_threads_lowers_the_default() -> None:
    assert _probe([], {**os.environ, "OMP_NUM_THREADS": "1"}) == [1, 1]
    many = {**os.environ, "OMP_NUM_THREADS": "999"}  # never more than the affinity allows
    n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    assert _probe([], many) == [n, n]
