"""``smile-grid run --launcher ray``: runs as Ray tasks on a local Ray, a killed worker's run
retried and resumed to the same numbers as the local launcher's."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

ray = pytest.importorskip("ray")
pytest.importorskip("torchrl")

from smile_marl import runs as rd  # noqa: E402
from smile_marl.experiments import grid as G  # noqa: E402
from smile_marl.experiments.ray_launcher import run_grid_ray  # noqa: E402
from tests.tiny import GRID_TINY  # noqa: E402

TINY = GRID_TINY


def _grid(tmp_path: Path, root: str, frames: int = 2048) -> list[G.RunSpec]:
    mfile = tmp_path / "methods.yml"
    mfile.write_text("ippo:\n  overrides: [doi=none, " + ", ".join(TINY) + "]\n"
                     "podt:\n  overrides: [doi=podt, " + ", ".join(TINY) + "]\n")  # fmt: skip
    gfile = tmp_path / f"{root}.yml"
    gfile.write_text(f"root: {tmp_path / root}\nframes: {frames}\nenvs: [hopper]\n"
                     "methods: [ippo, podt]\nseeds: [0]\n")  # fmt: skip
    return G.plan(G.load_grid(gfile), G.load_methods(mfile))


def _numbers(run: G.RunSpec) -> tuple[str, list[tuple[str, ...]]]:
    wall = {"time", "charts/SPS", "time/collect", "time/update"}
    with open(run.run_dir / "metrics.csv", newline="") as f:
        rows = [tuple(v for k, v in r.items() if k not in wall) for r in csv.DictReader(f)]
    return (run.run_dir / "eval.json").read_text(), rows


@pytest.fixture
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def _kill_the_worker_of(run: G.RunSpec, killed: dict, *, after_rows: int = 3) -> None:
    """When ``run``'s trainer has logged ``after_rows`` rows, SIGKILL the Ray worker running it
    (the trainer's parent: the task's process)."""
    deadline = time.time() + 300
    while time.time() < deadline:
        try:
            rows = (run.run_dir / "metrics.csv").read_text().count("\n") - 1
            info = json.loads((run.run_dir / rd.LOCK_FILE).read_text())
        except (OSError, ValueError):
            rows, info = 0, {}
        if rows >= after_rows and info.get("role") == "smile-train":
            stat = Path(f"/proc/{info['pid']}/stat").read_text()
            worker = int(stat.rsplit(")", 1)[1].split()[1])
            os.kill(worker, signal.SIGKILL)
            killed.update(worker=worker, trainer=info["pid"], rows=rows)
            return
        time.sleep(0.05)


@pytest.mark.integration
def test_a_grid_on_ray_with_a_killed_worker_equals_the_local_grid(tmp_path, local_ray) -> None:
    local = _grid(tmp_path, "local")
    assert set(G.run_grid(local, jobs=2, threads=1, log=lambda s: None).values()) == {"done"}

    runs = _grid(tmp_path, "ray")
    killed: dict = {}
    killer = threading.Thread(target=_kill_the_worker_of, args=(runs[1], killed), daemon=True)
    killer.start()
    said: list[str] = []
    outcome = run_grid_ray(runs, cpus_per_run=1, log=said.append)
    killer.join(timeout=5)
    assert outcome == {r.name: "done" for r in runs}, (outcome, said)
    assert killed, "the worker was never killed"
    provenance = (runs[1].run_dir / "provenance.jsonl").read_text().splitlines()
    events = [json.loads(line)["event"] for line in provenance]
    assert events == ["start", "resume"]  # the retried task resumed the killed run
    for mine, theirs in zip(runs, local):
        assert _numbers(mine) == _numbers(theirs), mine.name
    assert runs[1].holder() is None  # nobody holds a run dir at the end
    # a second call finds everything done and runs nothing
    assert run_grid_ray(runs, log=said.append) == {r.name: "done" for r in runs}


@pytest.mark.integration
def test_cli_refuses_launcher_options_that_do_not_go_together(tmp_path) -> None:
    grid_file = tmp_path / "g.yml"
    grid_file.write_text(f"root: {tmp_path / 'r'}\nframes: 512\nenvs: [hopper]\n"
                         "methods: [ippo]\nseeds: [0]\n")  # fmt: skip
    for args, needle in (
        (["--launcher", "ray", "--jobs", "2"], "--jobs and --threads go with the local launcher"),
        (["--address", "auto"], "--address and --cpus-per-run go with --launcher ray"),
    ):
        out = subprocess.run(
            [sys.executable, "-m", "smile_marl.experiments", "run", "--grid", str(grid_file),
             *args], capture_output=True, text=True, timeout=120,
        )  # fmt: skip
        assert out.returncode == 2 and needle in out.stderr, out.stderr
    with pytest.raises(ValueError, match=r"--cpus-per-run: expected an int >= 1, got 0"):
        run_grid_ray([], cpus_per_run=0)


@pytest.mark.integration
def test_smile_grid_stop_reaches_a_ray_grid_and_its_rerun_resumes(tmp_path, local_ray) -> None:
    runs = _grid(tmp_path, "ray", frames=6144)  # long enough for the stop to come first
    root = runs[0].run_dir.parent

    def stop_when_running() -> None:
        deadline = time.time() + 300
        while time.time() < deadline:
            metrics = runs[0].run_dir / "metrics.csv"
            if metrics.exists() and metrics.read_text().count("\n") >= 3:
                assert G.request_stop(root), "the Ray grid did not announce itself"
                return
            time.sleep(0.05)

    stopper = threading.Thread(target=stop_when_running, daemon=True)
    stopper.start()
    said: list[str] = []
    outcome = run_grid_ray(runs, log=said.append)
    stopper.join(timeout=5)
    # both runs were running (2 CPUs): Ray interrupts them or lets them finish (it does either,
    # by timing); a task that had not started would be "stopped"
    assert set(outcome.values()) <= {"stopped", "done", "interrupted"}, outcome
    assert any("stop requested" in s for s in said)
    assert not list(root.glob(".runner.*")) and not list(root.glob(".stop.*"))
    time.sleep(2)  # the cancelled tasks' trainers end
    again = run_grid_ray(runs, log=said.append)
    assert again == {r.name: "done" for r in runs}, (again, said)
    for run in runs:  # whether interrupted or not, each run is whole: one row per iteration
        with open(run.run_dir / "metrics.csv", newline="") as f:
            its = [int(r["iteration"]) for r in csv.DictReader(f)]
        assert its == list(range(1, 6144 // 128 + 1)), run.name
