"""The study's committed evidence (docs/study) is self-consistent: results.csv is what the
documented command derives from the run JSONs, and every JSON is a run of the registered design
on the registered commit, with the fields the pre-registration names."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest

from smile_marl.study.export import derive_results
from smile_marl.study.spec import load_study

STUDY = Path(__file__).resolve().parents[2] / "docs" / "study"
SPEC = load_study(STUDY)
RUNS = sorted((STUDY / "runs").glob("*.json"))
FIELDS = {"env", "method", "seed", "frames", "commit", "config", "evals", "final", "versions"}


@pytest.mark.skipif(not RUNS, reason="no study run exported yet")
def test_results_csv_is_derived_from_the_run_jsons(tmp_path: Path) -> None:
    shutil.copytree(STUDY / "runs", tmp_path / "runs")
    assert derive_results(tmp_path).read_text() == (STUDY / "results.csv").read_text()


@pytest.mark.skipif(not RUNS, reason="no study run exported yet")
def test_every_run_json_is_a_registered_run_with_its_evidence() -> None:
    registered = re.search(r"[0-9a-f]{40}", (STUDY / "REGISTRATION.md").read_text()).group(0)
    for path in RUNS:
        r = json.loads(path.read_text())
        assert FIELDS <= set(r), (path.name, sorted(FIELDS - set(r)))
        assert path.stem == f"{r['env']}__{r['method']}__{r['seed']}"
        assert (r["env"], r["method"]) in SPEC.planned, path.name  # a cell of the design
        assert r["seed"] in SPEC.seeds_of(r["env"]), path.name  # the registered seeds
        assert r["commit"] == registered and r["frames"] == 1003520, path.name
        # at the first batch boundary (4096 frames) past each multiple of 100k, the last of
        # them (1M) being the end
        frames = [e["frames"] for e in r["evals"]]
        assert frames == [-(-k * 100_000 // 4096) * 4096 for k in range(1, 11)], path.name
        assert all(len(e["returns"]) == 20 for e in r["evals"]), path.name
        assert r["final"]["returns"] == r["evals"][-1]["returns"], path.name
        assert (STUDY / "curves" / f"{path.stem}.csv").exists(), path.name
        if r["method"] in SPEC.graph_methods:
            assert r["doi"]["evaluation"]["analysable"] in (True, False), path.name


@pytest.mark.skipif(not RUNS, reason="no study run exported yet")
def test_the_committed_report_regenerates_byte_for_byte_from_the_study_file(tmp_path) -> None:
    """``python -m smile_marl.study report`` on a copy of docs/study (its study.yml and run
    JSONs) writes the committed README.md, SUMMARY.md, results.csv and plots, byte for byte."""
    pytest.importorskip("matplotlib")
    from smile_marl.study.report import write_report

    copy = tmp_path / "study"
    shutil.copytree(STUDY, copy)
    for name in ("README.md", "SUMMARY.md", "results.csv", *(p.name for p in STUDY.glob("*.png"))):
        (copy / name).unlink()
    shutil.copy(STUDY / "README.md", copy / "README.md")  # (its hand-written Reading is kept)
    write_report(copy)
    for name in ("README.md", "SUMMARY.md", "results.csv", *(p.name for p in STUDY.glob("*.png"))):
        assert (copy / name).read_bytes() == (STUDY / name).read_bytes(), name
