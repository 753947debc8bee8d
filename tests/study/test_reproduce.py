"""compare_exports pairs runs by name and compares their numbers, not their provenance."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from smile_marl.study.cli import main
from smile_marl.study.reproduce import compare_exports


def _record(returns: list[float], commit: str, frames: int = 1000) -> dict:
    return {
        "env": "hopper",
        "method": "ppo",
        "seed": 100,
        "frames": frames,
        "commit": commit,
        "cost": {"median_update_s": 1.0 if commit == "a" else 2.0},
        "evals": [
            {"frames": 500, "final": False, "returns": [1.0, 2.0]},
            {"frames": frames, "final": True, "returns": returns},
        ],
        "final": {"mean": sum(returns) / len(returns), "returns": returns},
    }


def _write(folder: Path, name: str, record: dict) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{name}.json").write_text(json.dumps(record))


def test_same_numbers_on_another_commit_are_identical_and_a_changed_return_is_not(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    _write(a, "hopper__ppo__100", _record([3.0, 4.0], "a"))
    _write(b, "hopper__ppo__100", _record([3.0, 4.0], "b"))  # other commit and cost: fine
    _write(a, "hopper__mappo__100", _record([3.0, 4.0], "a"))
    _write(b, "hopper__mappo__100", _record([3.0, 4.000001], "b"))
    _write(a, "only_in_a__x__1", _record([0.0], "a"))
    rows = compare_exports(a, b)
    assert [(n, ok) for n, ok, _ in rows] == [
        ("hopper__mappo__100", False),
        ("hopper__ppo__100", True),
    ]
    assert "evaluation at 1000 frames differs (max |Δreturn| 1e-06)" in rows[0][2]
    with pytest.raises(SystemExit) as stop:
        main(["compare", str(a), str(b)])
    assert stop.value.code == 1
    assert "1 of 2 run(s) in both are identical" in capsys.readouterr().out


def test_nothing_in_common_is_an_error(tmp_path: Path) -> None:
    _write(tmp_path / "a", "x__y__1", _record([1.0], "a"))
    (tmp_path / "b").mkdir()
    with pytest.raises(ValueError, match="no run is exported in both"):
        compare_exports(tmp_path / "a", tmp_path / "b")
    with pytest.raises(ValueError, match="not a folder"):
        compare_exports(tmp_path / "a", tmp_path / "missing")


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (lambda r: r.pop("final"), "final must hold"),
        (lambda r: r.update(frames="1000"), "frames must be a whole number"),
        (lambda r: r["final"].update(mean="big"), "final must hold"),
        (lambda r: r["evals"][0].update(returns=["1", "2"]), r"evals\[0\].returns"),
        (lambda r: r.update(env=None), "env must be a string"),
    ],
)
def test_a_malformed_record_is_one_line_naming_its_field(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], change, field: str
) -> None:
    from smile_marl.study.cli import main

    good, bad = _record([3.0, 4.0], "a"), _record([3.0, 4.0], "b")
    change(bad)
    _write(tmp_path / "a", "hopper__ppo__100", good)
    _write(tmp_path / "b", "hopper__ppo__100", bad)
    with pytest.raises(SystemExit) as exit_:
        main(["compare", str(tmp_path / "a"), str(tmp_path / "b")])
    assert exit_.value.code == 2
    [line] = capsys.readouterr().err.strip().splitlines()
    assert "hopper__ppo__100.json" in line and __import__("re").search(field, line), line
