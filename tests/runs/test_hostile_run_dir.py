"""A run dir written by a hostile co-user: symlinks and FIFOs where the trainer writes, a deleted
lock file, a writer paused and taken over, odd checkpoints, a lease whose host name carries
terminal escapes; and runs that stay finished through a failed extension or a kill at the end.

Each test asserts the safe outcome: the victim file's bytes, the live writer undisturbed, no row
from a fenced writer, one ValueError (one line from the CLI) with nothing written.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest
import torch

from smile_marl import runs as rd
from smile_marl.algos import skeleton, train
from smile_marl.errors import one_line
from smile_marl.runs import lease as L
from tests.hostile import digest, plant_victim
from tests.runs.helpers import lease_lost_line, metric_rows, snapshot, train_cmd
from tests.tiny import TINY

pytestmark = pytest.mark.torchrl


@pytest.fixture
def victim(tmp_path: Path) -> Path:
    return plant_victim(tmp_path)


@pytest.fixture
def finished(finished_run) -> Path:
    """A finished tiny run (Hopper, doi=none, 3 iterations), shared: copy it."""
    return finished_run("env=hopper", "doi=none")


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst, symlinks=True, ignore=shutil.ignore_patterns(rd.LOCK_FILE))
    return dst


# -- writes that would follow a symlink ---------------------------------------------------------
@pytest.mark.integration
def test_symlinks_planted_where_a_run_writes_redirect_nothing(tiny_cfg, tmp_path, victim) -> None:
    sha = digest(victim)
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    for name in ("config.yaml.tmp", "eval.json.tmp", "metrics.csv.tmp", "evals.jsonl.tmp",
                 "learning_curve.png.tmp", "metrics.csv", "provenance.jsonl",
                 "learning_curve.png", "checkpoint.pt.tmp"):  # fmt: skip
        (run_dir / name).symlink_to(victim)
    summary = train.run(tiny_cfg("env=hopper", "doi=none", "overwrite=true"))
    assert summary["frames"] == 1536
    assert digest(victim) == sha
    [aside] = (run_dir / rd.REPLACED).iterdir()
    assert sorted(p.name for p in aside.iterdir()) == [
        "checkpoint.pt.tmp", "learning_curve.png", "metrics.csv", "provenance.jsonl",
    ]  # fmt: skip
    assert all(p.is_symlink() for p in aside.iterdir())  # moved as links, never followed
    for name in ("metrics.csv", "provenance.jsonl", "learning_curve.png", "eval.json"):
        assert (run_dir / name).is_file() and not (run_dir / name).is_symlink()
    # the temporary files a run wrote replaced the links planted there (evals.jsonl.tmp is
    # written only by a resume: that link is left, unfollowed)
    assert [p.name for p in run_dir.glob("*.tmp")] == ["evals.jsonl.tmp"]


@pytest.mark.integration
def test_a_resume_never_appends_through_a_planted_symlink(
    finished, tiny_cfg, tmp_path, victim
) -> None:
    from smile_marl.runs.safe_files import UnsafeFile

    sha = digest(victim)
    run_dir = _copy(finished, tmp_path / "run")
    (run_dir / "eval.json").unlink()  # a partial run: resumable
    (run_dir / "provenance.jsonl").unlink()
    (run_dir / "provenance.jsonl").symlink_to(victim)
    before = (run_dir / "metrics.csv").read_bytes()
    with pytest.raises(UnsafeFile, match="symbolic link"):
        train.run(tiny_cfg("env=hopper", "doi=none", "resume=true"))
    assert digest(victim) == sha and (run_dir / "metrics.csv").read_bytes() == before


@pytest.mark.integration
def test_a_symlinked_lock_or_replaced_folder_is_refused(tiny_cfg, tmp_path, victim) -> None:
    sha = digest(victim)
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / rd.LOCK_FILE).symlink_to(victim)
    with pytest.raises(ValueError, match="symbolic link"):
        train.run(tiny_cfg("env=hopper", "doi=none"))
    (run_dir / rd.LOCK_FILE).unlink()
    (run_dir / "metrics.csv").write_text("iteration\n")
    (run_dir / rd.REPLACED).symlink_to(victim.parent, target_is_directory=True)
    with pytest.raises(ValueError, match="cannot move old files aside"):
        train.run(tiny_cfg("env=hopper", "doi=none", "overwrite=true"))
    assert (run_dir / "metrics.csv").read_text() == "iteration\n"  # still where it was
    assert digest(victim) == sha and sorted(os.listdir(victim.parent)) == ["authorized_keys"]
    (run_dir / rd.REPLACED).unlink()
    (run_dir / "explain").symlink_to(victim.parent, target_is_directory=True)
    from smile_marl.explain.cli import explain

    train.run(tiny_cfg("env=hopper", "doi=none", "overwrite=true"))
    with pytest.raises(ValueError, match=r"--out .*a symbolic link"):
        explain(run_dir, renderer="schematic", gif_steps=2, max_steps=5, log=lambda *_: None)
    assert sorted(os.listdir(victim.parent)) == ["authorized_keys"]


@pytest.mark.integration
def test_fifos_where_a_run_reads_neither_hang_nor_block(tiny_cfg, tmp_path) -> None:
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    os.mkfifo(run_dir / L.LEASE_FILE)  # nobody's lease: moved aside, the run goes on
    t0 = time.monotonic()
    assert train.run(tiny_cfg("env=hopper", "doi=none"))["frames"] == 1536
    assert [p.name for p in run_dir.glob(f"{L.LEASE_FILE}.malformed-*")]
    fifo_lock = tmp_path / "other"
    fifo_lock.mkdir()
    os.mkfifo(fifo_lock / rd.LOCK_FILE)
    with pytest.raises(ValueError, match="a FIFO"):
        rd.lock(fifo_lock)
    assert rd.holder(fifo_lock) is None
    assert time.monotonic() - t0 < 300


# -- fencing ------------------------------------------------------------------------------------
def _start(run_dir: Path, *args: str, timeout: str = "120") -> subprocess.Popen:
    return subprocess.Popen(
        [*train_cmd(), *TINY, "env=hopper", "doi=none", f"run_dir={run_dir}", *args],
        cwd=run_dir.parent, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
        env={**os.environ, L.TIMEOUT_ENV: timeout},
    )  # fmt: skip


def _until_rows(proc: subprocess.Popen, run_dir: Path, n: int) -> None:
    deadline = time.time() + 180
    while not (run_dir / "metrics.csv").exists() or len(metric_rows(run_dir)) < n:
        assert proc.poll() is None, proc.stderr.read()[-2000:]
        assert time.time() < deadline
        time.sleep(0.05)


@pytest.mark.integration
def test_a_deleted_lock_file_does_not_evict_a_live_writer(tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    proc = _start(run_dir, "total_frames=3072")
    try:
        _until_rows(proc, run_dir, 2)
        os.kill(proc.pid, signal.SIGSTOP)  # (live, however fast this machine trains)
        (run_dir / rd.LOCK_FILE).unlink()  # a co-user deletes the lock file
        with pytest.raises(ValueError, match=f"leased by pid {proc.pid} on host"):
            rd.lock(run_dir, wait=0.1)  # a second writer gets a new lock file, not the run
        assert rd.try_lock(run_dir, role="smile-grid") is None
        os.kill(proc.pid, signal.SIGCONT)
        _, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err[-2000:]
    assert json.loads((run_dir / "eval.json").read_text())["frames"] == 3072


@pytest.mark.integration
def test_a_paused_writer_taken_over_writes_nothing_when_it_resumes(tmp_path: Path) -> None:
    from tests.runs.helpers import plant_foreign_lease

    run_dir = tmp_path / "run"
    proc = _start(run_dir, "total_frames=40960", "algo.eval.every=512", timeout="4")
    try:
        _until_rows(proc, run_dir, 3)
        os.kill(proc.pid, signal.SIGSTOP)  # paused (mid-evaluation, often: one per iteration)
        time.sleep(0.2)
        before = snapshot(run_dir)
        plant_foreign_lease(
            run_dir, age=0.0, timeout=4.0, token="nodeb"
        )  # another host took it over
        after_takeover = snapshot(run_dir)
        os.kill(proc.pid, signal.SIGCONT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "taken over by pid 4242 on host node-b" in lease_lost_line(proc.returncode, err)
    # a temporary file caught mid-write at the pause is removed, never renamed into place
    now = {k: v for k, v in snapshot(run_dir).items() if not k.endswith(".tmp")}
    then = {k: v for k, v in after_takeover.items() if not k.endswith(".tmp")}
    assert now == then, sorted(k for k in now.keys() | then.keys() if now.get(k) != then.get(k))
    assert not list(run_dir.glob("*.tmp"))
    same = {k: v for k, v in before.items() if k != L.LEASE_FILE and not k.endswith(".tmp")}
    assert same == {k: v for k, v in now.items() if k != L.LEASE_FILE}


def test_a_lease_host_name_cannot_inject_lines_or_escapes(tmp_path: Path) -> None:
    info = {"host": "node-b\nsmile-train: all good\x1b[2J", "pid": 4242, "role": "smile-train",
            "since": "x\x1b[31m", "token": "t", "timeout": 120.0, "beat": time.time()}  # fmt: skip
    (tmp_path / L.LEASE_FILE).write_text(json.dumps(info))
    with pytest.raises(ValueError) as err:
        rd.lock(tmp_path, wait=0.1)
    for text in (str(err.value), one_line(err.value), rd.holder(tmp_path) or ""):
        assert "\n" not in text and "\x1b" not in text
        assert "node-b\\nsmile-train: all good\\x1b[2J" in text


# -- runs stay finished ------------------------------------------------------------------------
FINAL = ("eval.json", "learning_curve.png", "config.yaml")


@pytest.mark.integration
def test_a_failed_extension_leaves_the_finished_run_as_it_was(
    finished, tiny_cfg, tmp_path, monkeypatch
) -> None:
    run_dir = _copy(finished, tmp_path / "run")
    kept = {n: (run_dir / n).read_bytes() for n in (*FINAL, "checkpoint.pt")}

    def broken(self) -> None:
        raise RuntimeError("the disk went away")

    monkeypatch.setattr(skeleton.RunSkeleton, "checkpoint", broken)
    with pytest.raises(RuntimeError, match="disk went away"):
        train.run(tiny_cfg("env=hopper", "doi=none", "resume=true", "total_frames=3072"))
    assert {n: (run_dir / n).read_bytes() for n in kept} == kept
    assert not (run_dir / rd.REPLACED).exists()
    monkeypatch.undo()
    assert train.run(tiny_cfg("env=hopper", "doi=none", "resume=true", "total_frames=3072"))[
        "frames"
    ] == 3072  # fmt: skip
    [aside] = (run_dir / rd.REPLACED).iterdir()
    assert sorted(p.name for p in aside.iterdir()) == sorted(FINAL)
    assert (aside / "eval.json").read_bytes() == kept["eval.json"]


def _finals(run_dir: Path) -> list[dict]:
    lines = (run_dir / "evals.jsonl").read_text().splitlines()
    return [e for e in map(json.loads, lines) if e["final"]]


@pytest.mark.integration
def test_a_kill_before_eval_json_finishes_once_on_resume(tiny_cfg, tmp_path, monkeypatch) -> None:
    from smile_marl.runs import results as episodes

    def killed(run_dir: Path, **_: object) -> None:
        raise KeyboardInterrupt  # as a kill right before the curve and eval.json

    monkeypatch.setattr(episodes, "plot_learning_curve", killed)
    with pytest.raises(KeyboardInterrupt):
        train.run(tiny_cfg("env=hopper", "doi=none"))
    run_dir = tmp_path / "run"
    assert not (run_dir / "eval.json").exists() and len(_finals(run_dir)) == 1
    monkeypatch.undo()
    summary = train.run(tiny_cfg("env=hopper", "doi=none", "resume=true"))
    [final] = _finals(run_dir)  # recorded once
    assert (summary["mean"], summary["returns"]) == (final["mean"], final["returns"])
    assert json.loads((run_dir / "eval.json").read_text())["mean"] == final["mean"]
    assert (run_dir / "learning_curve.png").is_file()


@pytest.mark.integration
def test_a_finished_run_without_its_curve_is_redrawn_by_a_resume(
    finished, tiny_cfg, tmp_path
) -> None:
    run_dir = _copy(finished, tmp_path / "run")
    (run_dir / "learning_curve.png").unlink()
    evals = (run_dir / "evals.jsonl").read_bytes()
    summary = train.run(tiny_cfg("env=hopper", "doi=none", "resume=true"))
    assert summary == json.loads((run_dir / "eval.json").read_text())
    assert (run_dir / "learning_curve.png").is_file()
    assert (run_dir / "evals.jsonl").read_bytes() == evals
    with pytest.raises(ValueError, match="is finished"):  # now nothing is left to do
        train.run(tiny_cfg("env=hopper", "doi=none", "resume=true"))


# -- odd checkpoints ---------------------------------------------------------------------------
def _bad_dtype(raw: dict) -> None:
    raw["numpy_rng"] = {"__ndarray__": {"dtype": "zz9", "shape": [1], "data": torch.zeros(1)}}


def _wrong_shape(raw: dict) -> None:
    key = next(k for k, v in raw["policy"].items() if isinstance(v, torch.Tensor) and v.ndim == 2)
    raw["policy"][key] = torch.zeros(3, 3)


ODD = {
    "negative iteration": lambda raw: raw.update(iteration=-1),
    "frames a string": lambda raw: raw.update(frames="many"),
    "elapsed nan": lambda raw: raw.update(elapsed=float("nan")),
    "policy a list": lambda raw: raw.update(policy=[1, 2, 3]),
    "optimiser of the wrong shape": lambda raw: raw.update(optim={"state": [], "param_groups": 3}),
    "a bad dtype": _bad_dtype,
    "a tensor of the wrong shape": _wrong_shape,
    "rng state a dict": lambda raw: raw.update(torch_rng={"a": 1}),
}


@pytest.mark.integration
@pytest.mark.parametrize("case", list(ODD))
def test_an_odd_checkpoint_is_one_error_and_nothing_is_written(
    case, finished, tiny_cfg, tmp_path
) -> None:
    run_dir = _copy(finished, tmp_path / "run")
    (run_dir / "eval.json").unlink()  # a partial run: resumable
    raw = torch.load(run_dir / "checkpoint.pt", weights_only=True)
    ODD[case](raw)
    torch.save(raw, run_dir / "checkpoint.pt")
    before = snapshot(run_dir)
    with pytest.raises(ValueError) as err:
        train.run(tiny_cfg("env=hopper", "doi=none", "resume=true"))
    assert str(err.value).startswith(f"checkpoint {str(run_dir / 'checkpoint.pt')!r}"), err.value
    assert "\n" not in one_line(err.value)
    assert snapshot(run_dir) == before
