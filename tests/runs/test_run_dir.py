"""Run dirs you can trust: no foreign code runs, nothing is overwritten, one writer, a resume is
the same run, and every user error is one line with exit status 2.

The cases about processes run ``smile-train`` as a subprocess: a kill during a checkpoint write,
two processes on one run dir, a changed config on resume, a fresh run into a used dir.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from smile_marl import runs as rd
from smile_marl.algos import train
from smile_marl.runs.checkpoint import load_checkpoint
from tests.runs.helpers import metric_rows, smile_train_here, snapshot, train_cmd
from tests.runs.test_checkpoint import plant_payload
from tests.tiny import TINY

pytestmark = pytest.mark.torchrl


def _train(*args: str, cwd: Path, env: dict | None = None):
    """``smile-train`` with the tiny settings, in this process (:func:`smile_train_here`)."""
    return smile_train_here(*TINY, *args, cwd=cwd, env=env)


def _one_line_exit_2(out: subprocess.CompletedProcess, *needles: str) -> str:
    assert out.returncode == 2, (out.returncode, out.stderr[-3000:])
    lines = [ln for ln in out.stderr.splitlines() if ln.startswith("smile-")]
    assert len(lines) == 1 and "Traceback" not in out.stderr, out.stderr[-3000:]
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


@pytest.fixture
def finished(finished_run) -> Path:
    """A finished tiny run (3 iterations of 512 frames, A-PODT on Hopper), shared: copy it."""
    return finished_run("env=hopper")


def _copy(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst, ignore=shutil.ignore_patterns(rd.LOCK_FILE))
    return dst


# -- 1. safe loading ---------------------------------------------------------------------------
def test_a_crafted_checkpoint_never_runs_on_resume(finished: Path, tmp_path: Path) -> None:
    run_dir, marker = _copy(finished, tmp_path / "run"), tmp_path / "pwned"
    (run_dir / "eval.json").unlink()  # a partial run, as the grid would resume it
    plant_payload(run_dir / "checkpoint.pt", marker)
    before = snapshot(run_dir)
    out = _train("env=hopper", f"run_dir={run_dir}", "resume=true", cwd=tmp_path)
    _one_line_exit_2(out, "checkpoint.pt", "refused by the safe load", "exec")
    assert not marker.exists()
    assert snapshot(run_dir) == before  # refused before anything changed


@pytest.mark.integration
def test_a_crafted_checkpoint_never_runs_in_smile_explain(finished: Path, tmp_path: Path) -> None:
    from smile_marl.algos.trained import load_trained

    run_dir, marker = _copy(finished, tmp_path / "run"), tmp_path / "pwned"
    plant_payload(run_dir / "checkpoint.pt", marker)
    with pytest.raises(ValueError, match="refused by the safe load"):
        load_trained(run_dir)
    exe = Path(sys.executable).with_name("smile-explain")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "smile_marl.explain"]
    out = subprocess.run(
        [*cmd, str(run_dir), "--out", str(tmp_path / "x"), "--renderer", "schematic"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    _one_line_exit_2(out, "smile-explain:", "refused by the safe load")
    assert not marker.exists() and not (tmp_path / "x").exists()


def test_run_dir_configs_are_plain_yaml(finished: Path, tmp_path: Path) -> None:
    from smile_marl.algos.trained import load_trained

    run_dir = _copy(finished, tmp_path / "run")
    cfg = run_dir / "config.yaml"
    cfg.write_text("!!python/object/apply:os.system ['echo pwned']\n")
    with pytest.raises(ValueError, match=r"config\.yaml.*not valid YAML"):
        load_trained(run_dir)
    cfg.write_text(
        (finished / "config.yaml").read_text().replace("seed: 0", "seed: ${oc.env:HOME}")
    )
    with pytest.raises(ValueError, match="interpolation"):
        load_trained(run_dir)
    cfg.write_text("[1, 2]\n")
    with pytest.raises(ValueError, match="expected a mapping"):
        load_trained(run_dir)


# -- 2. nothing is overwritten -----------------------------------------------------------------
@pytest.mark.integration
def test_a_fresh_run_into_a_used_run_dir_is_refused_or_moves_it_aside(
    finished: Path, tmp_path: Path
) -> None:
    run_dir = _copy(finished, tmp_path / "run")
    (run_dir / "checkpoint.pt").unlink()  # no checkpoint: the case that used to be replaced
    before = snapshot(run_dir)
    out = _train("env=hopper", f"run_dir={run_dir}", cwd=tmp_path)
    line = _one_line_exit_2(out, "already holds a run", "metrics.csv", "eval.json")
    assert "resume=true" in line and "overwrite=true" in line
    assert snapshot(run_dir) == before

    out = _train("env=hopper", f"run_dir={run_dir}", "overwrite=true", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    (moved,) = (run_dir / "replaced").iterdir()
    assert {k: v for k, v in before.items()} == {
        str(Path(k).relative_to(f"replaced/{moved.name}")): v
        for k, v in snapshot(run_dir).items()
        if k.startswith("replaced/")
    }
    assert len(metric_rows(run_dir)) == 3 and (run_dir / "eval.json").exists()


# -- 3. one writer -----------------------------------------------------------------------------
@pytest.mark.integration
def test_two_processes_on_one_run_dir(tmp_path: Path) -> None:
    """A second trainer on a live run dir exits with the holder's pid; after a SIGKILL of the
    first no stale lock remains and a resume completes with one row per iteration. (The first
    is paused once it has logged a row: a live holder that writes nothing while the others
    try, so that the run can be short.)"""
    run_dir = tmp_path / "run"
    args = ("env=hopper", "doi=none", f"run_dir={run_dir}", "total_frames=5120")
    first = subprocess.Popen(
        [*train_cmd(), *TINY, *args],
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.time() + 120
        while not (run_dir / "metrics.csv").exists() or len(metric_rows(run_dir)) < 1:
            assert first.poll() is None and time.time() < deadline
            time.sleep(0.02)
        first.send_signal(signal.SIGSTOP)
        out = _train(*args, "resume=true", cwd=tmp_path)
        _one_line_exit_2(out, "is in use by", f"pid {first.pid}", "on host")
        out = _train(*args, cwd=tmp_path)
        _one_line_exit_2(out, "is in use by", f"pid {first.pid}")
        assert first.poll() is None  # the first run went on
    finally:
        first.send_signal(signal.SIGKILL)
        first.wait()
    assert rd.holder(run_dir) is None  # the kernel dropped the lock with the process
    out = _train(*args, "resume=true", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    its = [int(r["iteration"]) for r in metric_rows(run_dir)]
    assert its == list(range(1, 11))  # 5120 / 512 iterations, each once


# -- 4. a resume is the same run ---------------------------------------------------------------
def test_resume_refuses_changed_settings_and_non_booleans(finished: Path, tmp_path: Path) -> None:
    run_dir = _copy(finished, tmp_path / "run")
    (run_dir / "eval.json").unlink()
    before = snapshot(run_dir)
    out = _train(
        "env=hopper", f"run_dir={run_dir}", "resume=true", "algo.frames_per_batch=256",
        "algo.lr=0.001", cwd=tmp_path,
    )  # fmt: skip
    _one_line_exit_2(
        out, "algo.frames_per_batch: 512 -> 256", "algo.lr: 0.0003 -> 0.001", "only total_frames"
    )
    out = _train("env=hopper", f"run_dir={run_dir}", "resume=no", cwd=tmp_path)
    _one_line_exit_2(out, "config resume: expected a boolean", "write resume=false")
    out = _train("env=hopper", f"run_dir={run_dir}", "resume='false'", cwd=tmp_path)
    _one_line_exit_2(out, "config resume: expected a boolean")
    assert snapshot(run_dir) == before


@pytest.mark.integration
def test_resume_may_extend_total_frames_and_change_neutral_keys(
    finished: Path, tmp_path: Path
) -> None:
    run_dir = _copy(finished, tmp_path / "run")
    old_eval = (run_dir / "eval.json").read_bytes()
    out = _train(
        "env=hopper", f"run_dir={run_dir}", "resume=true", "total_frames=2560", "threads=1",
        "progress=false", "logger=csv", cwd=tmp_path,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    assert [int(r["frames"]) for r in metric_rows(run_dir)] == [512, 1024, 1536, 2048, 2560]
    assert json.loads((run_dir / "eval.json").read_text())["frames"] == 2560
    (moved,) = (run_dir / "replaced").iterdir()
    assert (moved / "eval.json").read_bytes() == old_eval  # the 1536-frame result is kept
    assert rd.read_config(moved / "config.yaml")["total_frames"] == 1536
    assert rd.read_config(run_dir / "config.yaml")["total_frames"] == 2560
    assert "[" not in out.stderr  # progress=false: no progress bar
    prov = [json.loads(x) for x in (run_dir / "provenance.jsonl").read_text().splitlines()]
    assert [(p["event"], p["frames"]) for p in prov] == [("start", 0), ("resume", 1536)]
    for p in prov:
        assert set(p["versions"]) >= {"torch", "torchrl", "tensordict", "mujoco", "numpy"}
        assert all(p["versions"][k] for k in ("torch", "torchrl", "tensordict", "mujoco", "numpy"))
        assert p["cpu"]["capability"] and p["cpu"]["model"]  # numbers depend on the CPU too
    assert prov[1]["commit"] == rd.source_commit()  # this checkout's commit (None outside git)


def test_a_swapped_checkpoint_is_refused(finished: Path, tmp_path: Path) -> None:
    """config.yaml and checkpoint.pt must describe the same run."""
    from smile_marl.runs.checkpoint import save_checkpoint

    run_dir = _copy(finished, tmp_path / "run")
    (run_dir / "eval.json").unlink()
    ck = load_checkpoint(run_dir / "checkpoint.pt")
    ck["config"]["seed"] = 5
    save_checkpoint(ck, run_dir / "checkpoint.pt")
    out = _train("env=hopper", f"run_dir={run_dir}", "resume=true", cwd=tmp_path)
    _one_line_exit_2(out, "(checkpoint.pt): seed: 5 -> 0")


# -- kill during a checkpoint write ------------------------------------------------------------
_KILLER = textwrap.dedent(
    """
    import os, signal, sys
    import torch
    from hydra import compose, initialize_config_dir
    from smile_marl.algos import train

    real, calls = torch.save, {"n": 0}

    def torn_save(obj, f):
        calls["n"] += 1
        if calls["n"] == 3:  # the checkpoint of iteration 2: write half of it, then die
            real(obj, f)
            f.flush()
            size = f.tell()
            f.truncate(size // 2)
            f.flush()
            os.kill(os.getpid(), signal.SIGKILL)
        return real(obj, f)

    torch.save = torn_save
    with initialize_config_dir(config_dir=str(train.CONFIG_DIR), version_base=None):
        cfg = compose("config", overrides=sys.argv[1:])
    train.run(cfg)
    """
)


@pytest.mark.integration
def test_sigkill_during_a_checkpoint_write_then_resume(tmp_path: Path) -> None:
    args = [*TINY, "env=hopper", "algo.eval.every=1024", "total_frames=2560"]
    killed = subprocess.run(
        [sys.executable, "-c", _KILLER, *args, f"run_dir={tmp_path / 'cut'}"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert killed.returncode == -signal.SIGKILL, killed.stderr[-2000:]
    cut = tmp_path / "cut"
    assert (cut / "checkpoint.pt.tmp").exists()  # the torn write
    assert load_checkpoint(cut / "checkpoint.pt")["iteration"] == 1  # the one before it
    out = _train("env=hopper", "algo.eval.every=1024", "total_frames=2560",
                 f"run_dir={cut}", "resume=true", cwd=tmp_path)  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    out = _train("env=hopper", "algo.eval.every=1024", "total_frames=2560",
                 f"run_dir={tmp_path / 'whole'}", cwd=tmp_path)  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    whole = tmp_path / "whole"
    assert metric_rows(cut) == metric_rows(whole)
    assert (cut / "eval.json").read_text() == (whole / "eval.json").read_text()
    assert (cut / "evals.jsonl").read_text() == (whole / "evals.jsonl").read_text()


# -- 5. user errors are one line ---------------------------------------------------------------
@pytest.mark.integration
@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["+algo.learning_rate=1"], ["config algo.learning_rate: unknown setting", "algo.lr"]),
        (["+algo.model.hiden=[8]"], ["config algo.model.hiden", "algo.model.hidden"]),
        (["seed=-1"], ["config seed: expected an int in [0, 2147483647]"]),
        (["seed=4294967296"], ["config seed"]),
        (["algo.anneal_lr=yes"], ["config algo.anneal_lr: expected a boolean", "=true"]),
    ],
)
def test_config_errors_are_one_line_exit_2(args, needles, tmp_path: Path) -> None:
    out = _train(*args, f"run_dir={tmp_path / 'r'}", cwd=tmp_path)
    _one_line_exit_2(out, "smile-train: ", *needles)
    assert not (tmp_path / "r").exists()


def test_smile_debug_shows_the_traceback(tmp_path: Path) -> None:
    out = _train("seed=-1", f"run_dir={tmp_path / 'r'}", cwd=tmp_path, env={"SMILE_DEBUG": "1"})
    assert out.returncode != 0 and "Traceback" in out.stderr and "config seed" in out.stderr


def test_run_dir_that_cannot_be_made(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("x")
    out = _train(f"run_dir={tmp_path / 'file' / 'run'}", cwd=tmp_path)
    _one_line_exit_2(out, "config run_dir: cannot make")
    out = _train(f"run_dir={tmp_path / 'file'}", cwd=tmp_path)
    _one_line_exit_2(out, "exists and is not a folder")


def test_a_logger_whose_package_is_missing(tiny_cfg, monkeypatch) -> None:
    import importlib.util

    from smile_marl.algos import config

    real = importlib.util.find_spec
    monkeypatch.setattr(
        config.importlib.util, "find_spec", lambda n, *a: None if n == "wandb" else real(n, *a)
    )
    with pytest.raises(ValueError, match="backend wandb needs the wandb package"):
        config.derive(tiny_cfg("logger=wandb"))


# -- algo.eval.every ---------------------------------------------------------------------------
@pytest.mark.integration
def test_periodic_evaluation_logs_and_changes_no_training_number(tiny_cfg, tmp_path) -> None:
    plain = train.run(tiny_cfg("env=hopper", run_dir=tmp_path / "plain"))
    every = train.run(tiny_cfg("env=hopper", "algo.eval.every=1000", run_dir=tmp_path / "every"))
    assert every == plain  # the final evaluation is the same, to the last digit
    a, b = metric_rows(tmp_path / "plain"), metric_rows(tmp_path / "every")
    assert [r["eval/return_mean"] for r in a] == ["", "", ""]
    assert [r["eval/return_mean"] != "" for r in b] == [False, True, True]  # 1024 and the end
    strip = lambda rows: [{k: v for k, v in r.items() if k != "eval/return_mean"} for r in rows]  # noqa: E731
    assert strip(a) == strip(b)
    evals = [json.loads(x) for x in (tmp_path / "every" / "evals.jsonl").read_text().splitlines()]
    assert [(e["frames"], e["final"]) for e in evals] == [(1024, False), (1536, True)]
    assert evals[-1]["returns"] == every["returns"] and len(evals[0]["returns"]) == 2
    (final,) = [
        json.loads(x) for x in (tmp_path / "plain" / "evals.jsonl").read_text().splitlines()
    ]
    assert final["final"] and final["returns"] == plain["returns"]


def test_a_run_killed_before_its_config_was_written_resumes(finished: Path, tmp_path) -> None:
    """The first checkpoint comes before config.yaml and metrics.csv: a run dir holding only a
    checkpoint resumes from it (its config comes from the checkpoint)."""
    run_dir = _copy(finished, tmp_path / "run")
    for name in ("config.yaml", "metrics.csv", "eval.json", "evals.jsonl"):
        (run_dir / name).unlink()
    out = _train("env=hopper", f"run_dir={run_dir}", "resume=true", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert rd.read_config(run_dir / "config.yaml")["seed"] == 0
    assert (run_dir / "eval.json").read_text() == (finished / "eval.json").read_text()
