"""``smile-grid run --launcher ray``: each run of a grid is a Ray task.

    smile-grid run --grid configs/grid/study.yml --launcher ray                  # a local Ray
    smile-grid run --grid ... --launcher ray --address auto --cpus-per-run 2     # your cluster

Each task claims its run dir's lock, starts ``smile-train`` for it (a fresh run, or a resume from
its checkpoint) with ``threads`` and OpenMP/MKL threads set to the task's ``num_cpus``, and waits
for it, exactly as the local pool does (:func:`~smile_marl.experiments.grid.start_run`); the run
dirs live under the grid's root, which must be storage every node sees. A task whose worker or
node dies is retried by Ray (``max_retries``), and the retry resumes the run from its last
checkpoint, so the results equal the local launcher's for the same seeds; a trainer killed by a
signal is retried the same way; a trainer that exits with an error (a config error: exit 2, a
crash) is not retried and is reported as failed. Without ``--address`` a Ray is started for the
call with the CPUs this process may use, and shut down at the end.

``smile-grid stop`` (with or without ``--now``) cancels the tasks left and waits for them to
end: a task that had not started is ``stopped``; one that was running either stops (Ray
interrupts it; its trainer gets SIGTERM) or finishes; every run not done resumes next time.

Ray is an extra (``pip install "smile-marl[ray]"``), imported only here.
"""

from __future__ import annotations

import os
import signal
import time
from typing import Any

from smile_marl.experiments.grid import RunSpec, start_run
from smile_marl.experiments.runners import Announcement
from smile_marl.runs.lease import LEASE_LOST_EXIT, lease_timeout

__all__ = ["TrainerKilled", "run_grid_ray"]


class TrainerKilled(RuntimeError):
    """The trainer was killed by a signal: Ray retries the task, which resumes the run."""


def _run_one(spec: RunSpec, cpus: int, lock_wait: float) -> str:
    """On a Ray worker: run ``spec`` to its end; the outcome, as :func:`run_grid`'s."""
    said: list[str] = []
    env = {**os.environ, "OMP_NUM_THREADS": str(cpus), "MKL_NUM_THREADS": str(cpus)}
    deadline = time.monotonic() + lock_wait
    while True:  # a retried task may find the lock held by its predecessor's dying trainer
        started = start_run(spec, threads=cpus, env=env, log=said.append)
        if started != "running elsewhere" or time.monotonic() > deadline:
            break
        time.sleep(1.0)
    if isinstance(started, str):
        return started
    proc, out = started
    try:
        code = proc.wait()
    except KeyboardInterrupt:  # ray.cancel: stop the trainer; it resumes next time
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=60)
        out.close()
        return "interrupted"
    out.close()
    if code < 0:
        raise TrainerKilled(f"{spec.name}: the trainer was killed by signal {-code}")
    if code == LEASE_LOST_EXIT:
        return "running elsewhere"  # another host took the run over (its lease had expired)
    return "done" if code == 0 and spec.state() == "done" else f"failed (exit {code})"


def run_grid_ray(
    runs: list[RunSpec],
    *,
    address: str | None = None,
    cpus_per_run: int = 1,
    max_retries: int = 3,
    lock_wait: float | None = None,
    log: Any = print,
) -> dict[str, str]:
    """Run every run that is not done as a Ray task of ``cpus_per_run`` CPUs; returns
    ``{name: outcome}`` as :func:`~smile_marl.experiments.grid.run_grid` does.

    ``address``: an existing cluster (``"auto"``, ``"ray://host:10001"``, ``"host:6379"``), or
    None for a local Ray started for the call. ``max_retries``: retries of a task whose worker
    died or whose trainer was killed. ``lock_wait``: how long a task waits for a run dir held
    elsewhere (a retry after a node died waits for the dead node's lease to expire; default: the
    lease timeout + 30 s, see :mod:`smile_marl.runs.lease`). Ctrl-C cancels the tasks (their runs
    resume next time).
    """
    import ray

    from smile_marl.cpus import available_cpus

    if isinstance(cpus_per_run, bool) or not isinstance(cpus_per_run, int) or cpus_per_run < 1:
        raise ValueError(f"--cpus-per-run: expected an int >= 1, got {cpus_per_run!r}")
    if lock_wait is None:
        lock_wait = lease_timeout() + 30.0
    todo = [r for r in runs if not r.finished]
    outcome = {r.name: "done" for r in runs if r.finished}
    started_here = not ray.is_initialized()
    if started_here:
        local = {"num_cpus": available_cpus()} if address is None else {}
        ray.init(address=address, include_dashboard=False, log_to_driver=False, **local)
    cluster = int(ray.cluster_resources().get("CPU", 0))
    log(f"smile-grid: {len(runs)} runs, {len(outcome)} done, {len(todo)} to run as Ray tasks "
        f"of {cpus_per_run} CPU(s) on {cluster} CPU(s)")  # fmt: skip
    if todo and cpus_per_run > cluster:
        raise ValueError(
            f"--cpus-per-run: {cpus_per_run} CPUs per run, but the Ray cluster has {cluster}"
        )
    task = ray.remote(num_cpus=cpus_per_run, max_retries=max_retries,
                      retry_exceptions=[TrainerKilled])(_run_one)  # fmt: skip
    refs = {task.remote(spec, cpus_per_run, lock_wait): (spec, time.time()) for spec in todo}
    pending = list(refs)
    roots = sorted({r.run_dir.parent for r in todo})
    # smile-grid stop finds this grid as it finds a local one
    announced = Announcement(roots, todo=len(todo), launcher="ray")
    try:
        while pending:
            if announced.stop_requested():
                log(f"smile-grid: stop requested; cancelling the {len(pending)} Ray task(s) "
                    "left (running ones stop; every run resumes next time)")  # fmt: skip
                for ref in pending:
                    ray.cancel(ref)
                ray.wait(pending, num_returns=len(pending), timeout=120)  # they end
                for ref in pending:
                    try:
                        result = ray.get(ref, timeout=0)
                    except ray.exceptions.RayError:  # cancelled before it ran, or while
                        result = "stopped"
                    outcome[refs[ref][0].name] = result
                pending = []
                break
            ready, pending = ray.wait(pending, num_returns=1, timeout=1.0)
            for ref in ready:
                spec, t0 = refs[ref]
                try:
                    result = ray.get(ref)
                except TrainerKilled as err:
                    result = f"failed ({err})"
                except ray.exceptions.RayError as err:  # retries spent: worker or node lost
                    first = str(err).strip().splitlines()[0] if str(err).strip() else ""
                    result = f"failed ({type(err).__name__}: {first[:200]})"
                outcome[spec.name] = result
                minutes = (time.time() - t0) / 60
                log(f"  {'done ' if result == 'done' else result:5s}  {spec.name} "
                    f"({minutes:.1f} min)")  # fmt: skip
    except KeyboardInterrupt:
        log("smile-grid: interrupted; cancelling the Ray tasks (their runs resume next time)")
        for ref in pending:
            ray.cancel(ref)
        for ref in pending:
            outcome[refs[ref][0].name] = "interrupted"
        raise
    finally:
        announced.close()
        if started_here:
            ray.shutdown()
    return outcome
