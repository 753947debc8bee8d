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
from smile_marl.study.report import PLANNED

STUDY = Path(__file__).resolve().parents[2] / "docs" / "study"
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
        planned = PLANNED.get((r["env"], r["method"]))
        assert planned and 100 <= r["seed"] < 100 + planned, path.name  # the registered seeds
        assert r["commit"] == registered and r["frames"] == 1003520, path.name
        # at the first batch boundary (4096 frames) past each multiple of 100k, the last of
        # them (1M) being the end
        frames = [e["frames"] for e in r["evals"]]
        assert frames == [-(-k * 100_000 // 4096) * 4096 for k in range(1, 11)], path.name
        assert all(len(e["returns"]) == 20 for e in r["evals"]), path.name
        assert r["final"]["returns"] == r["evals"][-1]["returns"], path.name
        assert (STUDY / "curves" / f"{path.stem}.csv").exists(), path.name
        if r["method"] in ("attention", "apodt", "apodt_paper"):
            assert r["doi"]["evaluation"]["analysable"] in (True, False), path.name
