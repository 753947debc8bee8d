"""A grid root written by a hostile co-user: runner and stop files that name other processes,
symlinks where the grid writes, FIFOs where it reads, a symlinked run dir, an alias bomb.

The safe outcome is asserted each time: the process a file names is alive, the victim file
has its bytes, the command ends in time with one line.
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

from smile_marl import runs as rd
from smile_marl.experiments import grid as G
from smile_marl.experiments import runners as R
from smile_marl.runs.processes import ProcessId
from tests.hostile import digest, plant_victim

BOMB = (
    'a: &a ["x","x","x","x","x","x","x","x","x"]\n'
    + "".join(f"{c}: &{c} [{','.join(['*' + p] * 9)}]\n" for p, c in zip("abcdefgh", "bcdefghi"))
    + "env: {name: hopper}\ndoi: {method: none}\nalgo: {loss: ppo}\nz: *i\n"
)


@pytest.fixture
def victim(tmp_path: Path) -> Path:
    return plant_victim(tmp_path)


@pytest.fixture
def sleeper():
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
    yield proc
    proc.kill()
    proc.wait()


def _runner(root: Path, pid: int, **fields) -> None:
    me = ProcessId.of(os.getpid())
    info = {"host": me.host, "boot": me.boot, "pid": pid, "start": None, "token": "t",
            "launcher": "local", "since": "", "timeout": 120.0, "beat": time.time()}  # fmt: skip
    info.update(fields)
    (root / f".runner.{R._safe(me.host)}.{pid}").write_text(json.dumps(info))


def _stop_now(root: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "smile_marl.experiments", "stop", "--now", "--root", str(root)],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip


@pytest.mark.integration
def test_stop_now_signals_no_process_that_a_runner_file_merely_names(tmp_path, sleeper) -> None:
    root = tmp_path / "root"
    root.mkdir()
    start = ProcessId.of(sleeper.pid).start
    (root / f".runner.{sleeper.pid}").write_text("")  # a bare pid (a plain touch)
    _runner(root, sleeper.pid)  # no start time: nothing proven
    for pid in (0, -1, 1):  # our own process group, every process, init
        _runner(root, pid, start=start)
    out = _stop_now(root)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == f"smile-grid: no grid is running in {root}"
    assert sleeper.poll() is None
    if start is not None:  # the right pid and start time, but not a grid: listed, not signalled
        _runner(root, sleeper.pid, start=start + 1)  # a reused pid: stale, removed
        assert R.live_runners(root) == []
        assert not list(root.glob(f".runner.*.{sleeper.pid}"))
        _runner(root, sleeper.pid, start=start)
        out = _stop_now(root)
        assert "1 grid(s)" in out.stdout and sleeper.poll() is None
    time.sleep(0.5)
    assert sleeper.poll() is None


@pytest.mark.integration
def test_fifos_and_symlinks_in_a_root_neither_hang_nor_redirect_stop(tmp_path, victim) -> None:
    root = tmp_path / "root"
    root.mkdir()
    sha = digest(victim)
    os.mkfifo(root / f".runner.{R._safe(socket.gethostname())}.4242")
    os.mkfifo(root / ".runner.node-b.4243")
    t0 = time.monotonic()
    assert _stop_now(root).returncode == 0
    assert time.monotonic() - t0 < 30
    announced = R.Announcement([root], todo=1, launcher="local")
    try:
        stop = root / f".stop.{announced.name}"
        stop.symlink_to(victim)  # planted after the grid started
        (root / f".runner.{announced.name}.tmp").symlink_to(victim)
        announced._beat()
        assert [r.pid for r in R.request_stop(root)] == [os.getpid()]
        assert announced.stop_requested() == "after"
        assert not stop.is_symlink()
    finally:
        announced.close()
    assert digest(victim) == sha


def _spec(root: Path, name: str = "hopper__ippo__0") -> G.RunSpec:
    return G.RunSpec("hopper", "ippo", 0, 512, (), root / name)


def test_a_symlinked_log_or_run_dir_is_left_alone(tmp_path, victim) -> None:
    root = tmp_path / "root"
    root.mkdir()
    sha = digest(victim)
    spec = _spec(root)
    (root / f"{spec.name}.log").symlink_to(victim)
    said: list[str] = []
    assert G.start_run(spec, threads=1, env=dict(os.environ), log=said.append) == "unreadable"
    assert "its log" in said[0] and "symbolic link" in said[0], said
    assert rd.holder(spec.run_dir) is None and not (spec.run_dir / "config.yaml").exists()
    other = _spec(root, "hopper__ippo__1")
    other.run_dir.symlink_to(victim.parent, target_is_directory=True)
    assert other.state() == "unreadable"
    assert G.start_run(other, threads=1, env=dict(os.environ), log=said.append) == "unreadable"
    assert "run dir is a symbolic link" in said[-1]
    assert digest(victim) == sha and sorted(os.listdir(victim.parent)) == ["authorized_keys"]


def test_an_alias_bomb_config_is_refused_at_once(tmp_path: Path) -> None:
    spec = _spec(tmp_path / "root")
    spec.run_dir.mkdir(parents=True)
    (spec.run_dir / "config.yaml").write_text(BOMB)
    (spec.run_dir / "checkpoint.pt").write_bytes(b"")
    t0 = time.monotonic()
    with pytest.raises(ValueError, match=r"holds a YAML alias \(\*a\)"):
        rd.read_config(spec.run_dir / "config.yaml")
    assert spec.state() == "unreadable"
    assert time.monotonic() - t0 < 5
    (spec.run_dir / "config.yaml").write_text("a: " + "[" * 200 + "]" * 200 + "\n")
    with pytest.raises(ValueError, match="nested deeper than 32 levels"):
        rd.read_config(spec.run_dir / "config.yaml")
