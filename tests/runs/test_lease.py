"""Run-dir leases across hosts: a live lease of another host refuses a writer, an expired one is
taken over, a writer that lost its lease writes nothing more, a lease handed down is taken up.

"Another host" is a lease file written as that host's writer would write it.
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from smile_marl import runs as rd
from smile_marl.runs import lease as L
from tests.runs.helpers import plant_foreign_lease


def test_a_lease_records_its_writer_beats_and_goes_with_its_release(tmp_path: Path) -> None:
    held = rd.lock(tmp_path)
    info = L.read_lease(tmp_path)
    assert info is not None and held.lease is not None
    assert (info.host, info.pid, info.role) == (socket.gethostname(), os.getpid(), "smile-train")
    assert info.token == held.lease.token and info.timeout == L.DEFAULT_TIMEOUT
    first = info.beat
    time.sleep(0.05)
    held.lease.beat()
    assert L.read_lease(tmp_path).beat > first
    held.check()  # ours: no error
    held.release()
    assert not (tmp_path / L.LEASE_FILE).exists() and rd.holder(tmp_path) is None


def test_the_heartbeat_thread_renews_the_lease(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv(L.TIMEOUT_ENV, "0.8")  # a beat every 0.1 s
    held = rd.lock(tmp_path)
    try:
        beats = set()
        deadline = time.time() + 5
        while len(beats) < 4 and time.time() < deadline:
            beats.add(L.read_lease(tmp_path).beat)
            time.sleep(0.05)
        assert len(beats) >= 4
    finally:
        held.release()


def test_a_live_lease_of_another_host_refuses_every_writer_and_changes_nothing(
    tmp_path: Path,
) -> None:
    plant_foreign_lease(tmp_path, age=5.0)
    before = (tmp_path / L.LEASE_FILE).read_bytes()
    with pytest.raises(ValueError) as err:
        rd.lock(tmp_path, wait=0.1)
    msg = str(err.value)
    assert "leased by pid 4242 on host node-b" in msg and "last heartbeat 5 s ago" in msg
    assert "taken over 120 s after its last heartbeat" in msg
    assert rd.try_lock(tmp_path, role="smile-grid") is None
    assert (tmp_path / L.LEASE_FILE).read_bytes() == before
    assert not list(tmp_path.glob(f"{L.LEASE_FILE}.*"))  # nothing moved aside
    assert "pid 4242 on host node-b" in (rd.holder(tmp_path) or "")  # status shows it
    assert rd.holder(tmp_path).endswith("s ago)")
    fd = os.open(tmp_path / rd.LOCK_FILE, os.O_RDONLY)  # the refusals left the flock free
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    finally:
        os.close(fd)


def test_an_expired_lease_of_another_host_is_taken_over_and_kept_aside(
    tmp_path: Path, capsys
) -> None:
    old = plant_foreign_lease(tmp_path, age=121.0)
    assert rd.holder(tmp_path) is None  # expired: nobody writes it
    held = rd.lock(tmp_path)
    try:
        assert held.lease.took_over is not None and held.lease.took_over.host == "node-b"
        aside = tmp_path / f"{L.LEASE_FILE}.expired-{old['token']}"
        assert json.loads(aside.read_text()) == old  # the record of what was taken over
        assert L.read_lease(tmp_path).host == socket.gethostname()
        err = capsys.readouterr().err
        assert "took over the expired lease of pid 4242 on host node-b" in err
    finally:
        held.release()


@pytest.mark.integration
def test_a_lease_of_this_host_whose_process_is_gone_is_taken_over_at_once(tmp_path: Path) -> None:
    child = subprocess.run(
        [sys.executable, "-c",
         "import sys; from smile_marl import runs as rd; "
         "h = rd.lock(sys.argv[1]); print(h.lease.token); import os; os._exit(0)", str(tmp_path)],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    token = child.stdout.strip()
    assert L.read_lease(tmp_path).token == token  # it died holding it (no release)
    held = rd.lock(tmp_path, wait=0.1)  # its flock went with it: no waiting for the timeout
    try:
        assert held.lease.took_over.token == token
    finally:
        held.release()


def test_a_writer_whose_lease_was_taken_over_writes_nothing_more(tmp_path: Path) -> None:
    held = rd.lock(tmp_path)
    try:
        plant_foreign_lease(tmp_path, age=0.0, token="newowner")  # node-b took it (we paused)
        with pytest.raises(L.LeaseLost) as err:
            held.check()
        assert "taken over by pid 4242 on host node-b" in str(err.value)
        with pytest.raises(L.LeaseLost):
            held.lease.beat()
            held.check()
    finally:
        held.release()
    assert L.read_lease(tmp_path).token == "newowner"  # the release left the new owner's lease


@pytest.mark.integration
def test_a_lease_handed_down_is_taken_up_by_the_child(tmp_path: Path) -> None:
    claim = rd.try_lock(tmp_path, role="smile-grid")
    assert claim is not None
    env = claim.handoff_env()
    assert set(env) == {rd.LOCK_FD_ENV, L.LEASE_TOKEN_ENV}
    token = claim.lease.token
    child = subprocess.Popen(
        [sys.executable, "-c",
         "import sys, json; from smile_marl import runs as rd; "
         "from smile_marl.runs import lease as L; "
         "h = rd.lock(sys.argv[1], wait=0.1); i = L.read_lease(sys.argv[1]); "
         "print(json.dumps([h.lease.token, i.role, i.pid, h.lease.took_over is None])); "
         "h.release()", str(tmp_path)],
        env={**os.environ, **env}, pass_fds=(claim.fd,), stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    claim.release(handed_down=True)
    out, _ = child.communicate(timeout=60)
    assert child.returncode == 0
    got_token, role, pid, fresh = json.loads(out)
    assert (got_token, role, pid, fresh) == (token, "smile-train", child.pid, True)
    assert not (tmp_path / L.LEASE_FILE).exists()  # the child released it at its end


def test_a_bad_lease_timeout_is_one_clear_error(monkeypatch) -> None:
    for bad in ("0", "-3", "soon", "inf", "nan"):
        monkeypatch.setenv(L.TIMEOUT_ENV, bad)
        with pytest.raises(ValueError, match=f"{L.TIMEOUT_ENV}: expected a positive number"):
            L.lease_timeout()
    monkeypatch.setenv(L.TIMEOUT_ENV, "30")
    assert L.lease_timeout() == 30.0


@pytest.mark.integration
@pytest.mark.torchrl
def test_a_trainer_taken_over_mid_run_stops_before_its_next_write(tmp_path: Path) -> None:
    """smile-train whose lease another host took (it was paused past the timeout) exits with
    LEASE_LOST_EXIT and one line, and writes no row, checkpoint or eval.json after noticing."""
    pytest.importorskip("torchrl")
    from tests.runs.helpers import lease_lost_line, metric_rows, train_cmd
    from tests.tiny import TINY

    run_dir = tmp_path / "run"
    args = ("env=hopper", "doi=none", f"run_dir={run_dir}", "total_frames=40960")
    proc = subprocess.Popen(
        [*train_cmd(), *TINY, *args], cwd=tmp_path, stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE, text=True, env={**os.environ, L.TIMEOUT_ENV: "4"},
    )  # fmt: skip
    try:
        deadline = time.time() + 120
        while not (run_dir / "metrics.csv").exists() or len(metric_rows(run_dir)) < 2:
            assert proc.poll() is None and time.time() < deadline
            time.sleep(0.05)
        plant_foreign_lease(run_dir, age=0.0, timeout=4.0, token="nodeb")
        rows_then = len(metric_rows(run_dir))
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    line = lease_lost_line(proc.returncode, err)
    assert "lease was taken over by pid 4242 on host node-b" in line
    assert len(metric_rows(run_dir)) <= rows_then + 1  # at most the row in flight at the swap
    assert not (run_dir / "eval.json").exists()
    assert L.read_lease(run_dir).token == "nodeb"  # the new owner's lease is left as it was
