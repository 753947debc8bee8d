"""The study's evidence: a finished run exports to a JSON and a curve, results.csv derives from
the JSONs alone, and an export refuses a run of another commit and never overwrites."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("torchrl")

from hydra import compose, initialize_config_dir

from smile_marl import runs as rd
from smile_marl.algos import train
from smile_marl.study import export as E
from tests.tiny import TINY


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> Path:
    """Two finished tiny runs: a graph method and a baseline, named as study runs."""
    root = tmp_path_factory.mktemp("study_runs")
    for method, overrides in (("apodt", ["doi=apodt"]), ("ppo", ["env.view=robot", "doi=none"])):
        with initialize_config_dir(config_dir=str(train.CONFIG_DIR), version_base=None):
            cfg = compose(
                "config",
                overrides=[*TINY, "env=hopper", "seed=3", "algo.eval.every=1024", *overrides,
                           f"run_dir={root / f'hopper__{method}__3'}"],
            )  # fmt: skip
        train.run(cfg)
    return root


TINY_STUDY = """\
title: A tiny study of the fixture's runs
frames: 1536
first_seed: 3
robots:
  hopper: {env: smile/HopperJoints-v0, joints: 3, random_return: 17.59, seeds: 1}
methods: [ppo, apodt]
graph_methods: [apodt]
reference: ppo
hypotheses:
  better: {statement: apodt beats ppo, test: improvement, a: apodt, b: ppo}
"""


def _out(tmp_path: Path, commit: str | None) -> Path:
    out = tmp_path / "study"
    out.mkdir()
    (out / "REGISTRATION.md").write_text(f"registered commit: `{commit or '0' * 40}`\n")
    (out / "study.yml").write_text(TINY_STUDY)
    return out


@pytest.mark.integration
def test_export_and_derive(runs: Path, tmp_path: Path) -> None:
    commit = rd.source_commit()
    if commit is None or commit.endswith("+dirty"):
        pytest.skip("needs a clean git checkout (the runs record its commit)")
    out = _out(tmp_path, commit)
    path = E.export_run(
        runs / "hopper__apodt__3", out, commit=commit, frames=1536, graph_methods=["apodt"]
    )
    r = json.loads(path.read_text())
    assert (r["env"], r["method"], r["seed"], r["frames"], r["commit"]) == (
        "hopper", "apodt", 3, 1536, commit,
    )  # fmt: skip
    assert [(e["frames"], e["final"]) for e in r["evals"]] == [(1024, False), (1536, True)]
    assert r["evals"][-1]["returns"] == r["final"]["returns"] and len(r["final"]["returns"]) == 2
    assert r["config"]["doi"]["method"] == "apodt" and r["versions"]["torch"]
    ev = r["doi"]["evaluation"]
    assert ev["analysable"] and ev["returns_max_rel_diff"] <= 1e-4
    assert 0 < ev["relative_row_entropy"] <= 1 and 0 <= ev["p_value"] <= 1
    assert sum(ev["postures"].values()) == ev["steps"]
    curve = list(csv.DictReader(open(out / "curves" / "hopper__apodt__3.csv")))
    assert [c["frames"] for c in curve] == ["512", "1024", "1536"] and curve[1]["eval_return"]
    assert (
        E.export_run(
            runs / "hopper__apodt__3", out, commit=commit, frames=1536, graph_methods=["apodt"]
        )
        == path
    )
    assert [p.name for p in E.export(runs, out, log=lambda _: None)] == ["hopper__ppo__3.json"]
    assert "doi" not in json.loads((out / "runs" / "hopper__ppo__3.json").read_text())
    table = E.derive_results(out)
    rows = list(csv.DictReader(open(table)))
    assert [(x["method"], x["seed"], x["frames"]) for x in rows] == [
        ("apodt", "3", "1536"), ("ppo", "3", "1536"),
    ]  # fmt: skip
    assert float(rows[0]["return"]) == r["final"]["mean"]
    # derived from the JSONs alone: the run dirs are not needed
    table.unlink()
    E.derive_results(out)
    assert list(csv.DictReader(open(table))) == rows
    # an exported run is never overwritten with other content
    p = out / "runs" / "hopper__ppo__3.json"
    p.write_text(p.read_text().replace('"seed": 3', '"seed": 3 '))
    with pytest.raises(ValueError, match="exports never overwrite"):
        E.export_run(runs / "hopper__ppo__3", out, commit=commit, frames=1536)


@pytest.mark.integration
def test_export_refuses_another_commit_and_short_runs(runs: Path, tmp_path: Path) -> None:
    out = _out(tmp_path, None)
    with pytest.raises(ValueError, match="not the registered"):
        E.export_run(runs / "hopper__ppo__3", out, commit="0" * 40, frames=1536)
    with pytest.raises(ValueError, match="finished at 1536 frames, not 1000000"):
        E.export_run(runs / "hopper__ppo__3", out, commit="0" * 40, frames=1_000_000)
    assert E.registered_commit(out) == "0" * 40
    (out / "REGISTRATION.md").write_text("nothing here\n")
    with pytest.raises(ValueError, match="registered commit"):
        E.registered_commit(out)


def test_one_export_at_a_time(tmp_path: Path) -> None:
    """A second export into the same folder waits for the first (an flock), then goes on."""
    import fcntl
    import threading
    import time

    out = _out(tmp_path, None)
    root = tmp_path / "runs"
    root.mkdir()
    said: list[str] = []
    with open(out / E.EXPORT_LOCK, "a") as held:
        fcntl.flock(held, fcntl.LOCK_EX)  # a first export, holding the lock
        second = threading.Thread(target=E.export, args=(root, out), kwargs={"log": said.append})
        second.start()
        deadline = time.time() + 30
        while not said and time.time() < deadline:
            time.sleep(0.01)
        time.sleep(0.2)
        assert said == [f"  another export into {out} is running; waiting for it"]
        assert second.is_alive() and not (out / "results.csv").exists()
        fcntl.flock(held, fcntl.LOCK_UN)
    second.join(timeout=30)
    assert not second.is_alive() and (out / "results.csv").exists()
    with pytest.raises(ValueError, match=r"export --root: .* is not a folder of run dirs"):
        E.export(tmp_path / "nope", out)


def test_export_takes_only_the_runs_of_the_studys_design(tmp_path: Path) -> None:
    """A run dir under --root that is no cell of study.yml's design (another robot, method or
    seed) is refused by name before anything is exported; so is a folder without study.yml."""
    out = _out(tmp_path, None)
    for name in ("walker2d__ppo__3", "hopper__sac__3", "hopper__ppo__4"):
        root = tmp_path / name / "runs"
        (root / name).mkdir(parents=True)
        with pytest.raises(ValueError, match=rf"{name}'?: not a run of the study's design"):
            E.export(root, out, log=lambda _: None)
        assert not (out / "runs").exists() and not (out / "results.csv").exists()
    (out / "study.yml").unlink()
    with pytest.raises(ValueError, match=r"study\.yml'?: missing; a study declares its design"):
        E.export(tmp_path / "nope", out)


@pytest.mark.integration
def test_export_keeps_the_graphs_rows_and_its_diagnostics_rederive_from_them(
    runs: Path, tmp_path: Path
) -> None:
    from smile_marl.study.doi import rederive
    from smile_marl.study.doi_rows import read_rows

    commit = rd.source_commit()
    if commit is None or commit.endswith("+dirty"):
        pytest.skip("needs a clean git checkout (the runs record its commit)")
    out = _out(tmp_path, commit)
    path = E.export_run(runs / "hopper__apodt__3", out, commit=commit, frames=1536,
                        graph_methods=["apodt"], keep_episodes=1)  # fmt: skip
    ev = json.loads(path.read_text())["doi"]["evaluation"]
    assert ev["analysable"] and ev["rows"]["file"] == "doi_rows/hopper__apodt__3"
    rows = read_rows(out / "doi_rows" / "hopper__apodt__3")
    assert len(np.unique(rows.episode)) == 1 and ev["steps"] == len(rows.episode)
    assert rows.doi.shape[1:] == (3, 3) and rows.doi.dtype == np.float16
    assert [(n, ok) for n, ok, _ in rederive(out)] == [("hopper__apodt__3", True)]
    # the same export again finds the same rows; other rows there are never overwritten
    (out / "runs" / "hopper__apodt__3.json").unlink()
    assert E.export_run(runs / "hopper__apodt__3", out, commit=commit, frames=1536,
                        graph_methods=["apodt"], keep_episodes=1) == path  # fmt: skip
    (out / "runs" / "hopper__apodt__3.json").unlink()
    with pytest.raises(ValueError, match="exist with other rows; never overwritten"):
        E.export_run(runs / "hopper__apodt__3", out, commit=commit, frames=1536,
                     graph_methods=["apodt"], keep_episodes=2)  # fmt: skip
