"""Grids across hosts: runner files with heartbeats, stop requests that reach another host's grid,
run dirs leased by another host skipped or (expired) taken over, and status saying where a run runs.

"Another host" is a runner or lease file written as that host's grid or trainer would.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from smile_marl.experiments import grid as G
from smile_marl.experiments import runners as R
from smile_marl.runs import lease as L


def _remote_runner(root: Path, *, age: float, pid: int = 777) -> Path:
    root.mkdir(parents=True, exist_ok=True)
    info = {"host": "node-b", "boot": "b0", "pid": pid, "start": 1234, "token": "t0ken",
            "launcher": "ray", "since": "2026-12-16T10:00:00", "timeout": 120.0, "runs": 4,
            "beat": time.time() - age}  # fmt: skip
    path = root / f".runner.node-b.{pid}"
    path.write_text(json.dumps(info) + "\n")
    return path


def test_an_announcement_beats_reads_stop_requests_and_cleans_up(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(R, "BEAT", 0.05)
    roots = [tmp_path / "a", tmp_path / "b"]
    ann = R.Announcement(roots, todo=3, launcher="local")
    try:
        name = f"{socket.gethostname()}.{os.getpid()}"
        files = [root / f".runner.{name}" for root in roots]
        first = json.loads(files[0].read_text())
        me = (socket.gethostname(), os.getpid(), 3)
        assert (first["host"], first["pid"], first["runs"]) == me
        time.sleep(0.3)
        assert json.loads(files[0].read_text())["beat"] > first["beat"]  # the heartbeat
        [found] = R.live_runners(roots[0])
        assert (found.pid, found.local, found.launcher) == (os.getpid(), True, "local")
        assert ann.stop_requested() is None
        (roots[1] / f".stop.{name}").write_text("after\n")
        assert ann.stop_requested() == "after"
        (roots[0] / f".stop.{name}").write_text("now\n")
        assert ann.stop_requested() == "now"
    finally:
        ann.close()
    assert not [p for root in roots for p in root.iterdir()]  # its files went with it


def test_stop_reaches_a_live_runner_of_another_host_and_not_a_dead_one(tmp_path: Path) -> None:
    live = _remote_runner(tmp_path, age=3.0, pid=777)
    _remote_runner(tmp_path, age=500.0, pid=778)  # its host died: no longer counts
    [runner] = R.live_runners(tmp_path)
    assert (runner.host, runner.pid, runner.launcher, runner.local) == ("node-b", 777, "ray", False)
    assert runner.describe() == "pid 777 on host node-b"
    assert R.request_stop(tmp_path) == [runner]
    assert (tmp_path / ".stop.node-b.777").read_text() == "after\n"
    assert R.request_stop(tmp_path, now=True) == [runner]  # no signal to another host's pid
    assert (tmp_path / ".stop.node-b.777").read_text() == "now\n"
    assert not (tmp_path / ".stop.node-b.778").exists()
    live.unlink()
    assert R.live_runners(tmp_path) == []


@pytest.mark.integration
def test_a_runner_file_from_before_hosts_were_named_proves_nothing(tmp_path: Path) -> None:
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (tmp_path / f".runner.{sleeper.pid}").write_text("3 runs to run\n")  # a bare pid
        assert R.live_runners(tmp_path) == []
        assert R.request_stop(tmp_path, now=True) == []
        assert sleeper.poll() is None  # no signal to the process a file names
        assert not list(tmp_path.glob(".stop.*"))
    finally:
        sleeper.kill()
        sleeper.wait()


@pytest.mark.integration
@pytest.mark.torchrl
def test_a_stop_now_written_by_another_host_stops_the_grid_for_a_resume(tmp_path: Path) -> None:
    from tests.experiments.test_grid import _files, _grid_cli, _wait_for

    gfile, mfile = _files(tmp_path, frames=4096)
    root = tmp_path / "runs"
    with _grid_cli(gfile, mfile) as proc:
        _wait_for("*/checkpoint.pt", root)
        [runner] = R.live_runners(root)
        runner.stop_file.write_text("now\n")  # as smile-grid stop --now on node-b writes it
        out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 130, out
    assert "interrupted; stopping the running runs" in out
    states = [r.state() for r in G.plan(G.load_grid(gfile), G.load_methods(mfile))]
    assert "partial" in states and "done" not in states, states
    assert not list(root.glob(".runner.*")) and not list(root.glob(".stop.*"))


@pytest.mark.integration
@pytest.mark.torchrl
def test_a_run_leased_by_another_host_is_skipped_shown_and_taken_over_once_expired(
    tmp_path: Path,
) -> None:
    from tests.experiments.test_grid import _files
    from tests.runs.helpers import plant_foreign_lease

    gfile, mfile = _files(tmp_path, methods=("ippo",))
    grid = G.load_grid(gfile)
    runs = [r for r in G.plan(grid, G.load_methods(mfile)) if r.seed == 0]
    [spec] = runs
    spec.run_dir.mkdir(parents=True)
    plant_foreign_lease(spec.run_dir, age=2.0)
    status = subprocess.run(
        [sys.executable, "-m", "smile_marl.experiments", "status", "--grid", str(gfile),
         "--methods-file", str(mfile)], capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    assert "hopper__ippo__0  (running: pid 4242 on host node-b" in status, status
    said: list[str] = []
    assert G.run_grid(runs, threads=1, log=said.append) == {spec.name: "running elsewhere"}
    assert any("running elsewhere: pid 4242 on host node-b" in s for s in said), said
    assert not (spec.run_dir / "config.yaml").exists()  # nothing written
    plant_foreign_lease(spec.run_dir, age=400.0)  # node-b died
    said.clear()
    assert G.run_grid(runs, threads=1, log=said.append) == {spec.name: "done"}
    assert any("lease  hopper__ippo__0: taken over from pid 4242 on host node-b" in s
               for s in said), said  # fmt: skip
    assert (spec.run_dir / f"{L.LEASE_FILE}.expired-f0reign").exists()
    assert not (spec.run_dir / L.LEASE_FILE).exists()  # released at the end
