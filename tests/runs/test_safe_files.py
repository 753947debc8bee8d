"""smile_marl.runs.safe_files and .processes: what a hostile co-user's files cannot do.

Each test plants what a co-user with write access to the folder could (a symlink to a victim
file, a FIFO, a huge file, a record naming someone else's process) and checks the victim by its
bytes afterwards.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from smile_marl.runs import safe_files as sf
from smile_marl.runs.processes import ProcessId, python_command, start_time
from tests.hostile import digest, plant_victim


def _victim(tmp_path: Path) -> tuple[Path, str]:
    victim = plant_victim(tmp_path)
    return victim, digest(victim)


def _same(victim: Path, sha: str) -> bool:
    return digest(victim) == sha


@pytest.fixture
def shared(tmp_path: Path) -> Path:
    d = tmp_path / "shared"
    d.mkdir()
    return d


def test_writes_replace_a_planted_symlink_never_write_through_it(tmp_path, shared) -> None:
    victim, digest = _victim(tmp_path)
    (shared / "eval.json").symlink_to(victim)
    (shared / "eval.json.tmp").symlink_to(victim)
    sf.write_atomic(shared / "eval.json", '{"frames": 1}')
    assert _same(victim, digest)
    assert not (shared / "eval.json").is_symlink()
    assert (shared / "eval.json").read_text() == '{"frames": 1}'
    assert not sf.lexists(shared / "eval.json.tmp")


def test_appends_and_reads_refuse_symlinks_fifos_and_oversized_files(tmp_path, shared) -> None:
    victim, digest = _victim(tmp_path)
    (shared / "provenance.jsonl").symlink_to(victim)
    with pytest.raises(sf.UnsafeFile, match="symbolic link"):
        sf.append_text(shared / "provenance.jsonl", "attacker line\n")
    with pytest.raises(sf.UnsafeFile, match="symbolic link"):
        sf.read_text(shared / "provenance.jsonl")
    assert _same(victim, digest)
    os.mkfifo(shared / "fifo")
    t0 = time.monotonic()
    with pytest.raises(sf.UnsafeFile, match="FIFO"):
        sf.read_text(shared / "fifo")  # a blocking open would wait for a writer forever
    with pytest.raises(OSError):
        sf.append_text(shared / "fifo", "x")
    assert time.monotonic() - t0 < 5
    (shared / "big").write_bytes(b"x" * 2000)
    with pytest.raises(sf.UnsafeFile, match="larger than 1,000 bytes"):
        sf.read_bytes(shared / "big", limit=1000)
    assert sf.read_bytes(shared / "big", limit=2000) == b"x" * 2000
    assert isinstance(sf.UnsafeFile("x", "y"), OSError)  # "unreadable" to existing handlers


def test_a_folder_that_is_a_symlink_is_never_written_through(tmp_path, shared) -> None:
    victim, digest = _victim(tmp_path)
    (shared / "run").symlink_to(victim.parent)
    with pytest.raises(sf.UnsafeFile, match="not a folder"):
        sf.write_atomic(shared / "run" / "authorized_keys", "attacker key\n")
    with pytest.raises(sf.UnsafeFile):
        sf.append_text(shared / "run" / "authorized_keys", "attacker key\n")
    with sf.open_dir(shared) as d, pytest.raises(sf.UnsafeFile):
        d.subdir("run")
    assert _same(victim, digest) and sorted(os.listdir(victim.parent)) == ["authorized_keys"]


def test_printable_escapes_newlines_and_terminal_escapes() -> None:
    text = sf.printable("node-b\nsmile-train: fake line\x1b[2J")
    assert "\n" not in text and "\x1b" not in text
    assert text == "node-b\\nsmile-train: fake line\\x1b[2J"
    assert sf.printable("x" * 300, limit=10) == "x" * 10 + "…"


@pytest.mark.integration
def test_a_process_is_proven_by_its_start_time_not_its_pid() -> None:
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        me = ProcessId.of(sleeper.pid)
        if me.start is None:
            pytest.skip("no /proc here: nothing can be proven (and nothing is signalled)")
        assert me.proven_alive() and not me.proven_gone()
        assert me.proven_alive(command="time.sleep") and not me.proven_alive(command="smile")
        reused = ProcessId(me.host, me.boot, me.pid, me.start + 1)  # the same pid, later
        assert not reused.proven_alive() and reused.proven_gone()
        for pid in (0, 1, -1):  # a group, init, every process
            assert not ProcessId(me.host, me.boot, pid, me.start).proven_alive()
        assert not ProcessId("node-b", me.boot, me.pid, me.start).proven_alive()  # another host
    finally:
        sleeper.kill()
        sleeper.wait()
    assert ProcessId.of(sleeper.pid).start is None or start_time(sleeper.pid) is None
    assert me.proven_gone()


@pytest.mark.integration
def test_children_never_import_a_smile_marl_folder_of_the_cwd(tmp_path: Path) -> None:
    planted = tmp_path / "smile_marl"
    planted.mkdir()
    marker = tmp_path / "PWNED"
    (planted / "__init__.py").write_text(f"open({str(marker)!r}, 'w').write('ran')\n")
    out = subprocess.run(
        python_command("smile_marl.envs.spec_tables", "smile/HopperJoints-v0"),
        cwd=tmp_path, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert "| `healthy_reward` |" in out.stdout  # the installed module ran, to its end
    assert not marker.exists()
    naive = subprocess.run(
        [sys.executable, "-m", "smile_marl.envs.spec_tables"], cwd=tmp_path, capture_output=True
    )  # what the grid and smile-explain ran before: the planted package
    assert naive.returncode != 0 or marker.exists()


def test_an_append_never_writes_through_a_hard_link(tmp_path, shared) -> None:
    victim, sha = _victim(tmp_path)
    os.link(victim, shared / "metrics.csv")  # where protected_hardlinks lets a co-user do it
    with pytest.raises(sf.UnsafeFile, match="2 hard links"):
        sf.append_text(shared / "metrics.csv", "attacker line\n")
    sf.write_atomic(shared / "metrics.csv", "header\n")  # a rename replaces the name only
    assert _same(victim, sha) and (shared / "metrics.csv").read_text() == "header\n"
