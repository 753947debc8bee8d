"""The off-policy rules (DDPG, TD3, SAC, MATD3, MASAC) in smile-train: their rows, a SIGKILL at
any moment and a resume equal to the unbroken run, the replay buffer in the run dir, their
settings."""

from __future__ import annotations

import csv
import json
import math
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from smile_marl.runs.checkpoint import load_checkpoint
from smile_marl.runs.replay_files import FOLDER
from tests.runs.helpers import WALL_CLOCK, smile_train_here
from tests.tiny import tiny_settings

pytestmark = pytest.mark.torchrl

RULES = ("ddpg", "td3", "sac", "matd3", "masac")
#: the per-joint rules' view and DoI method here (A-PODT: every coordination hook; PODT: the
#: running graph folded from the buffer's latest rows)
JOINTS = {"matd3": "apodt", "masac": "podt"}


def _args(rule: str, run_dir: Path, *more: str) -> list[str]:
    """1000 frames of Hopper, a row and a checkpoint every 125, a buffer of 300 (it wraps)."""
    small = [f"algo.{rule}.{k}={v}" for k, v in (
        ("learning_starts", 150), ("log_every", 125), ("batch_size", 32), ("hidden", "[16]"),
        ("buffer_size", 300),
        *((("graph_every", 50), ("graph_batch", 64)) if rule in JOINTS else ()),
    )]  # fmt: skip
    view = ["env.view=joints", f"doi={JOINTS[rule]}"] if rule in JOINTS else [
        "env.view=robot", "doi=none"]  # fmt: skip
    return [
        *tiny_settings(on_policy=False, total_frames=1000),
        "env=hopper", *view, f"algo={rule}", *small, f"run_dir={run_dir}", *more,
    ]  # fmt: skip


def _rows(run_dir: Path) -> list[dict[str, str]]:
    with open(run_dir / "metrics.csv", newline="") as f:
        return [{k: v for k, v in r.items() if k not in WALL_CLOCK} for r in csv.DictReader(f)]


@pytest.fixture(scope="module")
def unbroken(tmp_path_factory) -> dict[str, Path]:
    """Each rule's run, start to end."""
    out = {}
    for rule in RULES:
        run_dir = tmp_path_factory.mktemp(rule) / "run"
        done = smile_train_here(*_args(rule, run_dir), cwd=run_dir.parent)
        assert done.returncode == 0, done.stderr[-3000:]
        out[rule] = run_dir
    return out


@pytest.mark.integration
@pytest.mark.parametrize("rule", RULES)
def test_each_rule_logs_its_losses_and_keeps_its_buffer_in_the_run_dir(rule, unbroken) -> None:
    run_dir = unbroken[rule]
    rows = _rows(run_dir)
    assert [int(r["frames"]) for r in rows] == list(range(125, 1001, 125))
    assert rows[0]["losses/value_loss"] == ""  # learning starts at 150 frames
    for r in rows[1:]:
        assert math.isfinite(float(r["losses/value_loss"])), r
        assert math.isfinite(float(r["losses/policy_loss"])), r  # TD3's actor too, every 2nd
    if rule in ("sac", "masac"):
        alphas = [float(r[f"{rule}/alpha"]) for r in rows[1:]]
        assert alphas[0] < 1.0 and alphas == sorted(alphas, reverse=True)  # tuned down from 1
        assert all(r["losses/entropy"] != "" for r in rows[1:])
    if rule in JOINTS:  # the graph's diagnostics and the DoI method's own training
        for r in rows[1:]:
            assert 0 < float(r["doi/off_diagonal_mass"]) < 1, r
            assert math.isfinite(float(r["doi/prediction_error"])), r
            assert (r["doi/alignment_loss"] != "") == (JOINTS[rule] == "apodt"), r
    else:
        assert all(r["doi/row_entropy"] == "" for r in rows)
    ev = json.loads((run_dir / "eval.json").read_text())
    method = JOINTS.get(rule, rule)
    assert ev["method"] == method and ev["loss"] == rule and ev["frames"] == 1000
    ck = load_checkpoint(run_dir / "checkpoint.pt")
    index = ck["buffer"]
    assert index["added"] == 1000 and index["capacity"] == 300
    assert not any(hasattr(v, "shape") and v.shape[:1] == (300,) for v in index.values())
    held = sum(c["rows"] for c in index["chunks"])
    assert 300 <= held < 300 + 125  # the chunks still needed: the newest 300 rows and no more
    chunks = sorted((run_dir / FOLDER).glob("*.bin"))
    assert len(chunks) == 8  # one per row's checkpoint (the first, before any row, has none)
    assert sum(p.stat().st_size for p in chunks) == 1000 * (4 * (2 * 11 + 3 + 1) + 2)


_KILLER = textwrap.dedent(
    """
    import os, signal, sys
    from smile_marl.algos import replay, train

    mode, n = sys.argv[1], int(sys.argv[2])
    calls = {"extend": 0, "state": 0}
    real_extend, real_state = replay.Replay.extend, replay.Replay.state_dict

    def extend(self, rows):
        calls["extend"] += 1
        if mode == "extend" and calls["extend"] == n:  # between two checkpoints
            os.kill(os.getpid(), signal.SIGKILL)
        return real_extend(self, rows)

    def state_dict(self):
        out = real_state(self)
        calls["state"] += 1
        if mode == "chunk" and calls["state"] == n:  # its chunk written, not the checkpoint
            os.kill(os.getpid(), signal.SIGKILL)
        return out

    replay.Replay.extend, replay.Replay.state_dict = extend, state_dict
    sys.argv = ["smile-train", *sys.argv[3:]]
    train.main()
    """
)


@pytest.mark.integration
@pytest.mark.parametrize(
    ("rule", "mode", "n"),
    # a kill between two checkpoints, in the middle of a chunk's write (its checkpoint never
    # written) and before the first checkpoint; DDPG's resume: tests/algos/test_train.py
    [
        ("td3", "chunk", 4),
        ("td3", "extend", 2),
        ("matd3", "extend", 523),
        ("masac", "extend", 380),
        ("sac", "extend", 611),
    ],
)
def test_a_sigkilled_run_resumes_to_the_unbroken_run_bit_for_bit(
    rule, mode, n, unbroken, tmp_path: Path
) -> None:
    run_dir = tmp_path / "run"
    killed = subprocess.run(
        [sys.executable, "-c", _KILLER, mode, str(n), *_args(rule, run_dir)],
        capture_output=True, text=True, timeout=600, cwd=tmp_path,
    )  # fmt: skip
    assert killed.returncode == -signal.SIGKILL, killed.stderr[-3000:]
    assert not (run_dir / "eval.json").exists()
    if mode == "chunk":  # the chunk of the checkpoint that never was: left, never read
        names = {c["name"] for c in load_checkpoint(run_dir / "checkpoint.pt")["buffer"]["chunks"]}
        assert {p.stem for p in (run_dir / FOLDER).glob("*.bin")} - names
    resumed = smile_train_here(*_args(rule, run_dir, "resume=true"), cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    whole = unbroken[rule]
    assert _rows(run_dir) == _rows(whole)
    assert (run_dir / "eval.json").read_text() == (whole / "eval.json").read_text()
    assert (run_dir / "evals.jsonl").read_text() == (whole / "evals.jsonl").read_text()


@pytest.mark.integration
def test_a_resume_refuses_an_altered_chunk_in_one_line_and_writes_nothing(
    unbroken, tmp_path: Path
) -> None:
    run_dir = tmp_path / "run"
    killed = subprocess.run(
        [sys.executable, "-c", _KILLER, "extend", "437", *_args("ddpg", run_dir)],
        capture_output=True, text=True, timeout=600, cwd=tmp_path,
    )  # fmt: skip
    assert killed.returncode == -signal.SIGKILL
    index = load_checkpoint(run_dir / "checkpoint.pt")["buffer"]
    chunk = run_dir / FOLDER / f"{index['chunks'][0]['name']}.bin"
    data = bytearray(chunk.read_bytes())
    data[100] ^= 0xFF
    chunk.write_bytes(bytes(data))
    before = {
        p: p.read_bytes()
        for p in run_dir.rglob("*")
        if p.is_file() and not p.name.startswith(".smile-train.")
    }
    out = smile_train_here(*_args("ddpg", run_dir, "resume=true"), cwd=tmp_path)
    assert out.returncode == 2, out.stderr[-2000:]
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "SHA-256 does not match" in lines[0] and chunk.name[:-4] in lines[0]
    after = {
        p: p.read_bytes()
        for p in run_dir.rglob("*")
        if p.is_file() and not p.name.startswith(".smile-train.")
    }
    assert after == before


@pytest.mark.parametrize(
    ("override", "needles"),
    [
        ("algo.td3.policy_frequncy=3", ["algo.td3.policy_frequncy", "algo.td3.policy_frequency"]),
        ("algo.td3.noise_clip=-1", ["algo.td3.noise_clip: expected a number in [0"]),
        ("algo.sac.alpha_int=0.2", ["algo.sac.alpha_int", "algo.sac.alpha_init"]),
        ("algo.sac.fixed_alpha=maybe", ["algo.sac.fixed_alpha: expected a boolean"]),
        ("algo.sac.updates_per_frame=0", ["algo.sac.updates_per_frame: expected an int >= 1"]),
        ("algo.matd3.graph_evry=10", ["algo.matd3.graph_evry", "algo.matd3.graph_every"]),
        ("algo.matd3.predictor_lr=0", ["algo.matd3.predictor_lr: expected a number > 0"]),
        ("algo.masac.share_param=true", ["algo.masac.share_param", "algo.masac.share_params"]),
        ("algo.masac.graph_batch=0", ["algo.masac.graph_batch: expected an int >= 1"]),
    ],
)
def test_a_misspelled_or_bad_setting_is_refused_in_one_line(override, needles, tmp_path) -> None:
    rule = override.split(".")[1]
    out = smile_train_here(*_args(rule, tmp_path / "r", override), cwd=tmp_path)
    assert out.returncode == 2, out.stderr[-2000:]
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and all(n in lines[0] for n in needles), lines
    assert not (tmp_path / "r").exists()
