"""How many CPUs this process may use: the default thread count of the simulator and the trainer.

:func:`available_cpus` is the size of the process's CPU affinity mask (``os.sched_getaffinity``:
what ``taskset``, cgroup cpusets and schedulers such as Ray or Slurm leave it), lowered by a
positive ``OMP_NUM_THREADS`` where one is set; ``os.cpu_count()`` where the platform has no
affinity mask. Standard library only, so the env half can use it.
"""

from __future__ import annotations

import os

__all__ = ["available_cpus"]


def available_cpus() -> int:
    """The CPUs this process may run on (at least 1)."""
    try:
        n = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # macOS, Windows: no affinity mask
        n = os.cpu_count() or 1
    omp = os.environ.get("OMP_NUM_THREADS", "")
    if omp.isdigit() and int(omp) > 0:
        n = min(n, int(omp))
    return max(1, n)
