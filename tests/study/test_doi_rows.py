"""The learned graph's per-step evidence: its rows round-trip without pickle, a crafted file is
refused in one line, and the diagnostics re-derive from the stored rows exactly."""

from __future__ import annotations

import gzip
import json
import os
from pathlib import Path

import numpy as np
import pytest

from smile_marl.study.doi import diagnostics_of_rows, rederive
from smile_marl.study.doi_rows import DoIRows, read_rows, rows_of, write_rows

LABELS = np.array(["flight", "landing", "stance"])


def _steps(episodes: int = 6, T: int = 120, n: int = 4, seed: int = 0) -> tuple:
    """A float32 DoI [E·T, n, n] whose most-attended joint follows the posture, as a trainer's."""
    rng = np.random.default_rng(seed)
    posture = LABELS[rng.integers(0, 3, episodes * T)]
    logits = rng.standard_normal((episodes * T, n, n)).astype(np.float32)
    logits[np.arange(len(posture)), :, np.searchsorted(LABELS, posture) % n] += 2.0
    doi = np.exp(logits) / np.exp(logits).sum(-1, keepdims=True)
    episode = np.repeat(np.arange(episodes), T)
    return doi.astype(np.float32), posture, episode


def test_rows_round_trip_and_the_diagnostics_rederive_from_them(tmp_path: Path) -> None:
    doi, posture, episode = _steps()
    rows = rows_of(doi, posture, episode, episodes=5)
    assert rows.doi.dtype == np.float16 and len(np.unique(rows.episode)) == 5
    assert len(rows.episode) == 5 * 120
    meta, packed = write_rows(rows, tmp_path / "doi_rows" / "halfcheetah__matd3_apodt__200")
    back = read_rows(tmp_path / "doi_rows" / "halfcheetah__matd3_apodt__200")
    for k in ("doi", "posture", "episode"):
        assert np.array_equal(getattr(back, k), getattr(rows, k)), k
    info = json.loads(meta.read_text())
    assert info["steps"] == 600 and info["agents"] == 4 and info["labels"] == sorted(LABELS)
    assert packed.stat().st_size < info["bytes"]  # compressed
    got = diagnostics_of_rows(back.doi, back.posture, back.episode, seed=200)
    want = diagnostics_of_rows(rows.doi, rows.posture, rows.episode, seed=200)
    assert got == want and got["steps"] == 600
    assert got["excess_mi"] > 0.05 and got["p_value"] < 0.05  # the posture-dependent graph
    # float16 changes the numbers of the float32 rows a little, not their verdict
    full = diagnostics_of_rows(doi[: 5 * 120], posture[: 5 * 120], episode[: 5 * 120], seed=200)
    assert abs(full["relative_row_entropy"] - got["relative_row_entropy"]) < 1e-3


def test_evidence_is_never_overwritten(tmp_path: Path) -> None:
    rows = rows_of(*_steps(episodes=2), episodes=2)
    write_rows(rows, tmp_path / "r")
    with pytest.raises(ValueError, match="exists; evidence is never overwritten"):
        write_rows(rows, tmp_path / "r")


def _written(tmp_path: Path) -> tuple[Path, Path, Path]:
    stem = tmp_path / "r"
    meta, packed = write_rows(rows_of(*_steps(episodes=2), episodes=2), stem)
    return stem, meta, packed


@pytest.mark.parametrize(
    "craft, message",
    [
        (lambda m, p: p.write_bytes(p.read_bytes()[:-9] + b"\x00" * 9),
         "does not match its .json|not gzip data"),
        (lambda m, p: p.write_bytes(gzip.compress(b"\x00" * (1 << 20))),
         r"does not match its \.json \(size or SHA-256\)"),
        (lambda m, p: p.write_bytes(p.read_bytes() + gzip.compress(b"x")),
         r"does not match its \.json"),
        (lambda m, p: m.write_text(m.read_text().replace('"steps": 240', '"steps": 241')),
         "is not a smile_marl.doi_rows/1 layout"),
        (lambda m, p: m.write_text(m.read_text().replace('"format"', '"fmt"')),
         "is not a smile_marl.doi_rows/1 layout"),
        (lambda m, p: m.write_text("[1, 2"), r"its \.json is unreadable"),
        (lambda m, p: (p.unlink(), p.symlink_to("/etc/passwd")), r"its \.bin\.gz is unreadable"),
        (lambda m, p: (m.unlink(), os.mkfifo(m)), r"its \.json is unreadable.*FIFO"),
        (lambda m, p: p.write_bytes(b"\x00" * (4 << 20)), r"\.bin\.gz is unreadable.*larger"),
    ],
)  # fmt: skip
def test_a_crafted_file_is_refused_in_one_line(tmp_path: Path, craft, message) -> None:
    stem, meta, packed = _written(tmp_path)
    craft(meta, packed)
    with pytest.raises(ValueError, match=message) as err:
        read_rows(stem)
    assert "\n" not in str(err.value) and str(err.value).startswith("doi rows ")


def test_rows_of_another_shape_are_refused() -> None:
    with pytest.raises(ValueError, match=r"doi \(3, 2, 4\), expected \[3, n, n\]"):
        DoIRows(np.zeros((3, 2, 4), np.float16), np.array(["a"] * 3), np.zeros(3, int))


def test_the_study_command_rederives_every_stored_graph(tmp_path: Path, capsys) -> None:
    from smile_marl.study.cli import main

    out = tmp_path / "study"
    (out / "runs").mkdir(parents=True)
    for seed in (200, 201):
        name = f"hopper__matd3_apodt__{seed}"
        rows = rows_of(*_steps(episodes=5, n=3, seed=seed), episodes=5)
        write_rows(rows, out / "doi_rows" / name)
        ev = {"analysable": True, **diagnostics_of_rows(rows.doi, rows.posture, rows.episode,
                                                        seed=seed)}  # fmt: skip
        info = json.loads((out / "doi_rows" / f"{name}.json").read_text())
        ev["rows"] = {"file": f"doi_rows/{name}", "episodes": 5, "sha256": info["sha256"]}
        rec = {"env": "hopper", "method": "matd3_apodt", "seed": seed, "frames": 10,
               "final": {"mean": 1.0, "returns": [1.0]},
               "evals": [{"frames": 10, "final": True, "returns": [1.0]}],
               "doi": {"evaluation": ev}}  # fmt: skip
        (out / "runs" / f"{name}.json").write_text(json.dumps(rec))
    assert [ok for _, ok, _ in rederive(out)] == [True, True]
    main(["doi", "--out", str(out)])
    assert "2 of 2 run(s) re-derive from their rows" in capsys.readouterr().out
    path = out / "runs" / "hopper__matd3_apodt__201.json"
    rec = json.loads(path.read_text())
    rec["doi"]["evaluation"]["relative_row_entropy"] += 1e-9  # a summary that is not its rows'
    path.write_text(json.dumps(rec))
    with pytest.raises(SystemExit):
        main(["doi", "--out", str(out)])
    text = capsys.readouterr().out
    assert "hopper__matd3_apodt__201: DIFFERENT: differs in relative_row_entropy" in text
