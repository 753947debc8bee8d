"""A study's own file (study.yml): read with limits, every key checked, and a study of one's
own (other robots, methods, hypotheses and decision rules) analysed and reported by the same
tool as the first one."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from smile_marl.study.spec import TESTS, load_study, parse_study

FIRST = Path(__file__).resolve().parents[2] / "docs" / "study"

MINE = {
    "title": "Does my graph help a swimmer?",
    "folder": "studies/mine",
    "frames": 20480,
    "first_seed": 7,
    "robots": {
        "swimmer": {"env": "smile/SwimmerJoints-v0", "joints": 2, "random_return": 1.0,
                    "seeds": 6},
        "hopper": {"env": "smile/HopperJoints-v0", "joints": 3, "random_return": 20.0,
                   "seeds": 6, "skip": ["extra"]},
    },
    "methods": ["base", "mine", "extra"],
    "graph_methods": ["mine"],
    "reference": "base",
    "min_seeds": 4,
    "resamples": 500,
    "hypotheses": {
        "better": {"statement": "`mine` > `base`", "test": "improvement", "a": "mine",
                   "b": "base", "threshold": 0.6},
        "not_worse": {"statement": "`mine` within 0.2 of `base`", "test": "non_inferiority",
                      "a": "mine", "b": "base", "margin": 0.2},
        "graph": {"statement": "the graph is not uniform", "test": "graph", "method": "mine",
                  "robots": ["hopper"]},
    },
    "pairs": [["mine", "base"]],
}  # fmt: skip


def _write(folder: Path, data: dict) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "study.yml").write_text(json.dumps(data))  # JSON is YAML
    return folder


def test_the_first_studys_file_holds_its_registered_numbers() -> None:
    spec = load_study(FIRST)
    assert list(spec.robots) == ["halfcheetah", "walker2d", "hopper", "swimmer", "ant"]
    assert spec.robots["halfcheetah"].random_return == -321.43
    assert sum(spec.planned.values()) == 160 and spec.seeds_of("halfcheetah") == range(100, 110)
    assert list(spec.hypotheses) == ["H1", "H2", "H3", "H4", "H5"]
    h2 = spec.hypotheses["H2"]
    assert (h2.test, h2.a, h2.b, h2.margin) == ("non_inferiority", "apodt", "ppo", 0.10)
    assert spec.hypotheses["H4"].robots == ("halfcheetah", "walker2d", "hopper", "ant")
    assert {h.test for h in spec.hypotheses.values()} == set(TESTS)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.update(methds=[]), r"methds: unknown key; did you mean methods\?"),
        (lambda d: d.pop("reference"), "missing reference"),
        (lambda d: d.update(reference="ppo"), r"reference: 'ppo' is not one of \['base'"),
        (
            lambda d: d["hypotheses"]["better"].update(test="t_test"),
            r"hypotheses\.better\.test: expected one of \['improvement'",
        ),
        (
            lambda d: d["hypotheses"]["better"].update(b="sac"),
            r"hypotheses\.better\.b: 'sac' is not one of",
        ),
        (
            lambda d: d["hypotheses"]["better"].update(margin=0.1),
            r"hypotheses\.better\.margin: unknown key",
        ),
        (
            lambda d: d["hypotheses"]["not_worse"].pop("margin"),
            r"hypotheses\.not_worse: missing margin",
        ),
        (
            lambda d: d["hypotheses"]["not_worse"].update(margin=-0.1),
            r"margin: expected a number >= 0, got -0\.1",
        ),
        (
            lambda d: d["hypotheses"]["graph"].pop("robots"),
            r"hypotheses\.graph\.robots: expected the robots",
        ),
        (
            lambda d: d["robots"]["hopper"].update(joints=True),
            r"robots\.hopper\.joints: expected "
            "a whole number >= 1, got True",
        ),
        (
            lambda d: d["robots"]["hopper"].update(random_return=float("nan")),
            r"random_return: expected a finite number",
        ),
        (lambda d: d["robots"].update({"a__b": d["robots"]["hopper"]}), r"without '__'"),
        (lambda d: d["robots"]["hopper"].update(skip=["sac"]), r"skip: 'sac' is not one of"),
        (lambda d: d.update(pairs=[["mine"]]), r"pairs\[0\]: expected a pair"),
        (lambda d: d.update(methods=["base", "base"]), "names without repeats"),
        (
            lambda d: d["hypotheses"]["better"].update(threshold=1.5),
            r"better\.threshold: expected a probability in \[0, 1\], got 1\.5",
        ),
        (lambda d: d.update(weighting="seeds"), r"weighting: expected one of \['runs', 'robots'\]"),
        (lambda d: d.update(correction="bonferroni"), r"correction: expected one of"),
        (lambda d: d.update(correction="holm", alpha=1.5), r"alpha: expected a probability"),
        (
            lambda d: d.update(correction="holm", confirmatory=["graph"]),
            r"confirmatory: 'graph' is not one of \['better', 'not_worse'\]",
        ),
        (
            lambda d: d.update(confirmatory=["better"]),
            r"confirmatory: expected no list without correction: holm",
        ),
        (lambda d: d.update(leave_one_robot_out="yes"), r"leave_one_robot_out: expected true"),
        (lambda d: d.update(permutations=10), r"permutations: expected a whole number >= 100"),
        (lambda d: d.update(weighted="robots"), r"weighted: unknown key; did you mean weighting"),
    ],
)
def test_a_bad_study_file_is_one_error_naming_the_key(change, message) -> None:
    data = json.loads(json.dumps(MINE))
    change(data)
    with pytest.raises(ValueError, match=message):
        parse_study(data, "study file 'x'")


def test_the_study_file_is_read_with_limits(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"study\.yml'?: missing; a study declares"):
        load_study(tmp_path)
    (tmp_path / "study.yml").write_text("a: &x [1, 2]\nb: *x\n")
    with pytest.raises(ValueError, match="alias"):
        load_study(tmp_path)
    (tmp_path / "study.yml").unlink()
    os.mkfifo(tmp_path / "study.yml")  # a FIFO planted in its place: never opened for reading
    with pytest.raises(ValueError, match=r"study\.yml'?: unreadable \(.*a FIFO, not a regular"):
        load_study(tmp_path)


def _record(env: str, method: str, seed: int, ret: float, doi: dict | None = None) -> dict:
    rec = {
        "env": env, "method": method, "seed": seed, "frames": 20480,
        "final": {"mean": ret, "std": 0.0, "episodes": 4, "returns": [ret] * 4},
        "evals": [{"frames": 20480, "final": True, "returns": [ret] * 4}],
        "cost": {"median_update_s": 0.1},
    }  # fmt: skip
    if doi is not None:
        rec["doi"] = {"evaluation": doi}
    return rec


def test_a_study_of_ones_own_is_analysed_by_its_own_rules(tmp_path: Path) -> None:
    """Other robots, methods, seeds, hypothesis names, thresholds and margins: the verdicts
    follow the file's rules, and the report names its own hypotheses, pairs and design."""
    pytest.importorskip("rliable")
    from smile_marl.study.report import write_report

    out = _write(tmp_path / "mine", MINE)
    (out / "runs").mkdir()
    rng = np.random.default_rng(0)
    for env, random in (("swimmer", 1.0), ("hopper", 20.0)):
        for k in range(7, 13):
            for method, gain in (("base", 100.0), ("mine", 170.0), ("extra", 100.0)):
                if env == "hopper" and method == "extra":
                    continue
                ret = random + gain * (1 + 0.05 * rng.standard_normal())
                doi = None
                if method == "mine":
                    doi = {"analysable": True, "relative_row_entropy": 0.99, "excess_mi": 0.001,
                           "p_value": 0.5}  # fmt: skip
                rec = _record(env, method, k, float(ret), doi)
                (out / "runs" / f"{env}__{method}__{k}.json").write_text(json.dumps(rec))
    text = write_report(out)
    assert text.startswith("# Does my graph help a swimmer?\n")
    assert "**30 of 30 runs in.**" in text and "Provisional" not in text
    assert "`python -m smile_marl.study report --out studies/mine`" in text
    assert "(500 resamples)" in text and "R_random → R_base per robot" in text
    rows = {line.split(" | ")[0].strip("| "): line for line in text.splitlines()
            if line.startswith(("| better", "| not_worse", "| graph"))}  # fmt: skip
    assert set(rows) == {"better", "not_worse", "graph"} and "H1" not in text
    assert "P(mine > base)" in rows["better"] and "**supported**" in rows["better"]
    assert "IQM(mine) − IQM(base), normalised" in rows["not_worse"]
    assert "**supported**" in rows["not_worse"]
    # a uniform graph: ρ above the (default) bound, MI below the floor
    assert "relative row entropy ρ < 0.95" in rows["graph"] and "**not supported**" in rows["graph"]
    assert "## The learned graphs (graph's diagnostics)" in text
    assert "| swimmer | `mine` − `base` | 6, 6 |" in text  # the file's pairs, Welch's test
    assert "| hopper | 6/6 | 6/6 |  |" in text  # the design: extra skipped on hopper
    summary = (out / "SUMMARY.md").read_text()
    assert "**30 of 30 runs in** (complete" in summary and "| better | `mine` > `base` |" in summary
    # the threshold is the file's: P(mine > base) = 1 everywhere here, whose interval holds 1
    data = json.loads(json.dumps(MINE))
    data["hypotheses"]["better"]["threshold"] = 1.0
    _write(out, data)
    again = write_report(out)
    better = next(line for line in again.splitlines() if line.startswith("| better"))
    assert "P(mine > base) | 1.000 [1.000, 1.000] | **inconclusive**" in better


def test_runs_outside_the_design_are_refused(tmp_path: Path) -> None:
    from smile_marl.study.report import write_report

    out = _write(tmp_path / "mine", MINE)
    (out / "runs").mkdir()
    rec = _record("walker2d", "base", 7, 1.0)
    (out / "runs" / "walker2d__base__7.json").write_text(json.dumps(rec))
    with pytest.raises(ValueError, match=r"robot 'walker2d' or method 'base' is not in the study"):
        write_report(out)
    assert not (out / "README.md").exists() and not (out / "results.csv").exists()


def test_check_describes_the_design_and_holds_the_grid_to_it(tmp_path: Path, capsys) -> None:
    """``python -m smile_marl.study check``: the first study's grid is its design; a grid that
    runs one seed fewer, or other frames, is refused with the runs that differ."""
    from smile_marl.study.check import check_study
    from smile_marl.study.cli import main

    configs = FIRST.parents[1] / "configs" / "grid"
    lines = check_study(FIRST, configs / "study.yml", configs / "study_methods.yml")
    assert lines[0].endswith("26 cell(s), 160 run(s) of 1000000 frames")
    assert lines[-1].endswith("runs exactly this design")
    assert any(line.startswith("  H2 (non_inferiority)") and "above -0.1" in line for line in lines)
    grid = (configs / "study.yml").read_text()
    short = tmp_path / "short.yml"
    short.write_text(
        grid.replace("seeds: [100, 101, 102, 103, 104]", "seeds: [100, 101, 102, 103]")
    )
    with pytest.raises(ValueError, match=r"the study plans ant__apodt__104, which the grid does"):
        check_study(FIRST, short, configs / "study_methods.yml")
    frames = tmp_path / "frames.yml"
    frames.write_text(grid.replace("frames: 1000000", "frames: 500000"))
    with pytest.raises(ValueError, match=r"the grid runs \[500000\] frames, the study 1000000"):
        check_study(FIRST, frames, configs / "study_methods.yml")
    out = _write(tmp_path / "mine", MINE)
    main(["check", "--out", str(out)])
    said = capsys.readouterr().out
    assert said.startswith("Does my graph help a swimmer?: 2 robot(s), 3 method(s), 5 cell(s), 30 ")
    assert "  better (improvement): `mine` > `base`: P(mine > base), supported if its interval " \
           "lies above 0.6" in said  # fmt: skip
    (out / "study.yml").write_text("title: [")
    with pytest.raises(SystemExit) as err:
        main(["check", "--out", str(out)])
    assert err.value.code == 2 and "not plain YAML" in capsys.readouterr().err
