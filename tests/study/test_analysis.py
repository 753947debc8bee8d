"""The registered analysis on synthetic runs: a known difference is detected, no difference gives
an interval that holds the null, fewer than 5 seeds gives points only."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rliable")

from smile_marl.study.analysis import Run, holm, verdict
from smile_marl.study.analysis import Study as _Study
from smile_marl.study.spec import load_study

STUDY_DIR = Path(__file__).resolve().parents[2] / "docs" / "study"
FIRST = load_study(STUDY_DIR)  # the first registered study's design and hypotheses
ENVS = tuple(FIRST.robots)
R_RANDOM = {name: robot.random_return for name, robot in FIRST.robots.items()}


def Study(runs: list[Run]) -> _Study:
    """The first study's analysis of ``runs``."""
    return _Study(runs, FIRST)


def _study_folder(out: Path, study_file: str | None = None) -> Path:
    """A study folder with an empty ``runs/`` and its ``study.yml`` (default: the first
    study's)."""
    (out / "runs").mkdir(parents=True)
    text = (STUDY_DIR / "study.yml").read_text() if study_file is None else study_file
    (out / "study.yml").write_text(text)
    return out


def _runs(
    effect: dict[str, float], *, seeds: int = 5, spread: float = 0.1, seed: int = 0
) -> list[Run]:
    """Scores around R_random + (1 + effect[method]) · 1000 per robot, so that ppo's median is
    close to R_random + 1000 and the normalised effect is ~effect[method]."""
    rng = np.random.default_rng(seed)
    runs = []
    for env in ENVS:
        n = 10 if env == "halfcheetah" else seeds
        for method, e in effect.items():
            for k in range(n):
                score = R_RANDOM[env] + 1000 * (1 + e + spread * rng.standard_normal())
                runs.append(Run(env, method, 100 + k, float(score)))
    return runs


def test_a_known_improvement_is_detected() -> None:
    study = Study(_runs({"ppo": 0.0, "mappo": 0.0, "apodt": 0.5}))
    pt, lo, hi = study.improvement("apodt", "mappo")
    assert pt > 0.95 and lo > 0.5 and verdict(lo, hi, 0.5) == "supported"
    h = study.hypotheses()
    assert h["H1"]["verdict"] == "supported"
    assert h["H2"]["verdict"] == "supported"  # far better than the margin
    d, dlo, dhi = h["H2"]["value"]
    assert 0.3 < d < 0.7 and dlo < d < dhi


def test_no_difference_gives_an_interval_that_holds_the_null() -> None:
    """With no difference the intervals hold the null (P = 0.5, D = 0) in most datasets: in 60
    simulated studies of the registered size, at least 85% of them (nominal 95%; 92% and 96%
    in a 100-study simulation)."""
    rng = np.random.default_rng(123)
    holds_p = holds_d = 0
    for i in range(60):
        study = Study(_runs({"ppo": 0.0, "mappo": 0.0, "apodt": 0.0}, spread=0.2, seed=i))
        _, lo, hi = study.improvement("apodt", "mappo")
        holds_p += lo < 0.5 < hi
        _, lo, hi = study.iqm_difference("apodt", "ppo")
        holds_d += lo < 0 < hi
    assert holds_p >= 51 and holds_d >= 51, (holds_p, holds_d)
    study = Study(_runs({"ppo": 0.0, "apodt": 0.0}, spread=0.2, seed=int(rng.integers(1000))))
    s, slo, shi = study.slope("apodt", "ppo")
    assert abs(s) < 0.1 and slo < s < shi  # no trend with the number of joints


def test_a_clear_loss_is_not_supported() -> None:
    study = Study(_runs({"ppo": 0.0, "mappo": 0.0, "apodt": -0.5}))
    h = study.hypotheses()
    assert h["H1"]["verdict"] == "not supported" and h["H2"]["verdict"] == "not supported"


def test_a_growing_advantage_gives_a_positive_slope() -> None:
    rng = np.random.default_rng(1)
    runs = []
    for env, n in (("swimmer", 2), ("hopper", 3), ("walker2d", 6), ("ant", 8)):
        for k in range(5):
            runs.append(
                Run(env, "ppo", k, R_RANDOM[env] + 1000 * (1 + 0.05 * rng.standard_normal()))
            )
            runs.append(
                Run(
                    env,
                    "apodt",
                    k,
                    R_RANDOM[env] + 1000 * (1 + 0.1 * n + 0.05 * rng.standard_normal()),
                )
            )
    pt, lo, hi = Study(runs).slope("apodt", "ppo")
    assert pt == pytest.approx(0.1, abs=0.03) and lo > 0 and verdict(lo, hi, 0.0) == "supported"


def test_spearman_is_exact_over_the_robots_orderings() -> None:
    """A monotone advantage over 4 robots of distinct joints: ρ = 1, and of the 24 orderings
    of the joints only the identity and its reverse reach |ρ| = 1, so p = 2/24."""
    runs = []
    for env, n in (("swimmer", 2), ("hopper", 3), ("walker2d", 6), ("ant", 8)):
        for k in range(5):
            runs.append(Run(env, "ppo", k, R_RANDOM[env] + 1000.0 * (1 + 0.01 * k)))
            runs.append(Run(env, "apodt", k, R_RANDOM[env] + 1000.0 * (1 + 0.1 * n + 0.01 * k)))
    rho, p = Study(runs).spearman("apodt", "ppo")
    assert rho == pytest.approx(1.0) and p == pytest.approx(2 / 24)
    rho, p = Study(runs[:20]).spearman("apodt", "ppo")  # swimmer and hopper only: too few robots
    assert math.isnan(rho) and math.isnan(p)


def test_the_aggregate_iqm_pools_normalised_scores_over_robots() -> None:
    study = Study(_runs({"ppo": 0.0, "apodt": 0.5}, spread=0.05))
    pt, lo, hi = study.aggregate_iqm("apodt")
    assert pt == pytest.approx(1.5, abs=0.05) and lo < pt < hi and hi - lo < 0.2
    runs = [r for r in study.runs if not (r.method == "apodt" and r.env == "ant")]
    runs += [Run("ant", "apodt", 100 + k, R_RANDOM["ant"] + 9000.0) for k in range(5)]  # 9× ppo
    skewed = Study(runs)
    assert skewed.aggregate_iqm("apodt", ["hopper", "walker2d"])[0] == pytest.approx(1.5, abs=0.1)
    # the 5 outlying ant runs of 30 lie in the top quartile the IQM trims: the IQM holds...
    assert skewed.aggregate_iqm("apodt")[0] == pytest.approx(1.5, abs=0.1)
    # ...while ant alone is ~9
    assert skewed.aggregate_iqm("apodt", ["ant"])[0] == pytest.approx(9.0, abs=0.2)


def test_holms_adjustment() -> None:
    # sorted: 0.005·4 = 0.02, 0.01·3 = 0.03, 0.03·2 = 0.06, max(0.06, 0.04·1) = 0.06
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])  # capped at 1
    out = holm([0.02, math.nan, 0.04])  # a NaN is left out of the family
    assert out[0] == pytest.approx(0.04) and math.isnan(out[1]) and out[2] == pytest.approx(0.04)


def test_welchs_test_detects_a_known_difference_and_is_holm_corrected() -> None:
    study = Study(_runs({"ppo": 0.0, "mappo": 0.0, "apodt": 0.5}))
    rows = study.welch_tests([("apodt", "mappo"), ("apodt", "ppo"), ("mappo", "ppo")])
    assert len(rows) == 3 * len(ENVS)
    for r in rows:
        assert r["p_holm"] >= r["p"]
        if r["a"] == "apodt":  # half PPO's gain over random, 10% noise: unmistakable
            assert r["p_holm"] < 1e-3 and r["difference"] > 300
    same = [r for r in rows if (r["a"], r["b"]) == ("mappo", "ppo")]
    assert np.median([r["p"] for r in same]) > 0.05  # no difference: no small p-values
    ref = __import__("scipy.stats").stats.ttest_ind(
        study.raw[("hopper", "apodt")], study.raw[("hopper", "mappo")], equal_var=False
    )
    hopper = next(r for r in rows if r["env"] == "hopper" and r["b"] == "mappo")
    assert hopper["p"] == pytest.approx(ref.pvalue) and hopper["seeds"] == (5, 5)


def test_fewer_than_five_seeds_give_points_not_intervals() -> None:
    study = Study(_runs({"ppo": 0.0, "apodt": 0.2}, seeds=3))
    pt, lo, hi = study.cell_iqm("hopper", "apodt")
    assert math.isfinite(pt) and lo is None and hi is None
    pt, lo, hi = study.improvement("apodt", "ppo")  # hopper's 3-seed cells: no interval
    assert lo is None and verdict(lo, hi, 0.5) == "inconclusive"
    pt, lo, hi = study.cell_iqm("halfcheetah", "apodt")  # 10 seeds there
    assert lo is not None and lo < pt < hi


def test_normalisation_and_non_finite_returns() -> None:
    runs = [Run("hopper", "ppo", k, R_RANDOM["hopper"] + 100.0 * (k + 1)) for k in range(5)]
    runs.append(Run("hopper", "apodt", 0, float("nan")))
    study = Study(runs)
    assert study.reference("hopper") == pytest.approx(R_RANDOM["hopper"] + 300.0)
    assert study.norm[("hopper", "ppo")].tolist() == pytest.approx([1 / 3, 2 / 3, 1, 4 / 3, 5 / 3])
    assert study.norm[("hopper", "apodt")].tolist() == [0.0]  # NaN counts as the random policy


def test_h4_reads_the_graph_diagnostics() -> None:
    def doi(rho: float, mi: float) -> dict:
        return {"analysable": True, "relative_row_entropy": rho, "excess_mi": mi, "p_value": 0.01}

    runs = [Run("halfcheetah", "apodt", k, 0.0, doi=doi(0.8 + 0.01 * k, 0.2)) for k in range(5)]
    runs += [Run("halfcheetah", "ppo", k, 1.0) for k in range(5)]
    assert Study(runs).graph("halfcheetah", "apodt")["verdict"] == "supported"
    uniform = [Run("halfcheetah", "apodt", k, 0.0, doi=doi(0.99, 0.001)) for k in range(5)]
    assert Study(uniform).graph("halfcheetah", "apodt")["verdict"] == "not supported"
    broken = [Run("halfcheetah", "apodt", 0, 0.0, doi={"analysable": False})]
    g = Study(broken).graph("halfcheetah", "apodt")
    assert g["seeds"] == 0 and g["not_analysable"] == 1 and g["verdict"] == "inconclusive"
    other = [Run("walker2d", "attention", k, 0.0, doi=doi(0.5, 0.3)) for k in range(5)]
    g = Study(other).graph("walker2d", "attention")  # every graph method, every robot, alike
    assert g["seeds"] == 5 and g["entropy"][0] == pytest.approx(0.5) and g["verdict"] == "supported"


def test_the_vectorised_statistics_are_rliables() -> None:
    from rliable import metrics

    from smile_marl.study.analysis import iqm, prob_improvement

    rng = np.random.default_rng(3)
    for n, m in ((5, 5), (10, 5), (7, 3)):
        x, y = rng.normal(size=n), rng.normal(size=m).round(1)
        y[0] = x[0]  # a tie
        assert float(iqm(x)) == pytest.approx(metrics.aggregate_iqm(x[:, None]), abs=1e-12)
        if n == m:  # rliable's score matrices need as many runs on both sides
            ref = metrics.probability_of_improvement(x[:, None], y[:, None])
            assert float(prob_improvement(x, y)) == pytest.approx(ref, abs=1e-12)
    batch = rng.normal(size=(4, 6))
    assert iqm(batch).shape == (4,) and float(iqm(batch)[2]) == pytest.approx(float(iqm(batch[2])))


def test_the_report_regenerates_from_the_jsons_alone(tmp_path) -> None:
    """A synthetic set of run JSONs: the report writes its tables, plots and verdicts, keeps the
    hand-written reading, and a second regeneration is byte for byte the same."""
    import json

    from smile_marl.study.report import write_report

    out = _study_folder(tmp_path / "study")
    for r in _runs({"ppo": 0.0, "mappo": 0.0, "full_central": 0.1, "apodt": 0.3}):
        evals = [{"frames": f, "final": f == 1003520, "returns": [r.final * f / 1003520] * 20}
                 for f in (102400, 512000, 1003520)]  # fmt: skip
        rec = {"env": r.env, "method": r.method, "seed": r.seed, "frames": 1003520,
               "final": {"mean": r.final, "std": 0.0, "episodes": 20, "returns": [r.final] * 20},
               "evals": evals, "cost": {"median_update_s": 0.5}}  # fmt: skip
        if r.method == "apodt":
            rec["doi"] = {"evaluation": {"analysable": True, "relative_row_entropy": 0.9,
                                         "excess_mi": 0.05, "p_value": 0.01}}  # fmt: skip
        (out / "runs" / f"{r.env}__{r.method}__{r.seed}.json").write_text(json.dumps(rec))
    text = write_report(out)
    assert "**155 of 160 runs in.**" in text or "runs in.**" in text
    assert "| H1 |" in text and "**supported**" in text
    assert "## Secondary: Welch's t-test" in text
    assert "| hopper | `apodt` − `mappo` | 5, 5 |" in text
    graph_row = "| halfcheetah | `apodt` | 10 (0) | 0.900 [0.900, 0.900] | 0.050 [0.050, 0.050] |"
    assert graph_row in text
    assert "Spearman ρ(apodt)" in text
    assert "| **normalised, all its robots** | 1.00 [" in text  # ppo's, normalised by itself
    assert "halfcheetah+walker2d" not in text  # every method ran everywhere: one aggregate row
    for f in ("iqm.png", "improvement.png", "profiles.png", "curves.png", "results.csv"):
        assert (out / f).exists(), f
    readme = out / "README.md"
    readme.write_text(readme.read_text().replace(
        "(written by hand once the results are in; kept on regeneration)", "My reading."
    ))  # fmt: skip
    again = write_report(out)
    assert "My reading." in again and write_report(out) == again


HOPPER_PPO_100 = {  # one finished run's JSON, as export writes it (the fields the report reads)
    "env": "hopper", "method": "ppo", "seed": 100, "frames": 1003520,
    "final": {"mean": 900.0, "std": 0.0, "episodes": 20, "returns": [900.0] * 20},
    "evals": [{"frames": 1003520, "final": True, "returns": [900.0] * 20}],
}  # fmt: skip


def _one_run(out):
    """A study folder holding :data:`HOPPER_PPO_100` alone."""
    import json

    _study_folder(out)
    (out / "runs" / "hopper__ppo__100.json").write_text(json.dumps(HOPPER_PPO_100))
    return out


def test_the_report_of_a_study_just_begun(tmp_path) -> None:
    """One run in: every hypothesis inconclusive, the run's points shown, nothing raises."""

    from smile_marl.study.report import write_report

    out = _one_run(tmp_path / "study")
    text = write_report(out)
    assert "**1 of 160 runs in.**" in text and "Provisional" in text
    assert text.count("**inconclusive**") == 5
    assert "900 (points only) (1: 900)" in text


def test_the_report_says_how_the_first_registrations_reruns_compare(tmp_path) -> None:
    import json

    from smile_marl.study.report import write_report

    out, rec = _one_run(tmp_path / "study"), HOPPER_PPO_100
    first = out / "first_registration" / "runs"
    first.mkdir(parents=True)
    for name, ret in (("hopper__ppo__100", 900.0), ("hopper__mappo__100", 1.0)):
        old = dict(rec, final=dict(rec["final"], returns=[ret] * 20))
        (first / f"{name}.json").write_text(json.dumps(old))
    text = write_report(out)
    assert "Of the 2 runs exported under the first registration" in text
    assert "1 have been rerun on the registered commit: **1 of 1 identical**" in text
    rerun = dict(rec, method="mappo", evals=[dict(rec["evals"][0], returns=[1.5] * 20)])
    (out / "runs" / "hopper__mappo__100.json").write_text(json.dumps(rerun))
    text = write_report(out)
    assert "**1 of 2 identical**" in text and "* `hopper__mappo__100`: evaluation at" in text


def test_the_report_writes_its_summary_and_nothing_outside_its_folder(tmp_path) -> None:
    from smile_marl.study.report import write_report

    out = _one_run(tmp_path / "study")
    top = tmp_path / "README.md"
    top.write_text("# a front page of yours\n")
    before = sorted(p.name for p in tmp_path.iterdir())
    write_report(out)
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # only out/ was written
    assert top.read_text() == "# a front page of yours\n"
    summary = (out / "SUMMARY.md").read_text()
    assert summary.startswith("# The study in one table\n\n**1 of 160 runs in**")
    assert summary.count("**inconclusive**") == 5 and "[README.md](README.md)" in summary
    write_report(out)
    assert (out / "SUMMARY.md").read_text() == summary  # regenerating changes nothing


@pytest.mark.integration
def test_the_report_needs_no_torch(tmp_path) -> None:
    """``pip install ".[study]"`` regenerates the report: torch, torchrl, tensordict and hydra
    blocked, the report of a synthetic study is the one written with them importable."""
    import subprocess
    import sys

    from smile_marl.study.report import write_report

    out = _one_run(tmp_path / "study")
    code = (
        "import sys\n"
        "class Block:\n"  # a finder that refuses the torch stack (as if not installed)
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] in ('torch', 'torchrl', 'tensordict', 'hydra', 'wandb'):\n"
        "            raise ModuleNotFoundError(f'No module named {name!r}')\n"
        "sys.meta_path.insert(0, Block())\n"
        "from smile_marl.study.cli import main\n"
        f"main(['report', '--out', {str(out)!r}])\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=tmp_path)
    blocked = (out / "README.md").read_text()
    assert "**1 of 160 runs in.**" in blocked and (out / "iqm.png").exists()
    assert write_report(out) == blocked


# -- the second study's analysis: equal weighting, permutation tests, Holm, one robot left out --
def _with(**changes) -> object:
    """The first study's design with the given analysis keys changed."""
    import dataclasses

    return dataclasses.replace(FIRST, **changes)


def _shifted(runs: list[Run], env: str, method: str, by: float) -> list[Run]:
    """``runs`` with the final returns of one (robot, method) cell raised by ``by``."""
    return [
        Run(r.env, r.method, r.seed, r.final + (by if (r.env, r.method) == (env, method) else 0.0))
        for r in runs
    ]


def test_robots_weigh_the_same_under_equal_weighting() -> None:
    """HalfCheetah's 10 seeds carry the whole effect: pooling runs weighs it twice a 5-seed
    robot; ``weighting: robots`` gives exactly the mean of the robots' IQM differences."""
    runs = _runs({"ppo": 0.0, "apodt": 0.0}, spread=0.05)
    runs = _shifted(runs, "halfcheetah", "apodt", 800.0)
    by_runs, by_robots = _Study(runs, FIRST), _Study(runs, _with(weighting="robots"))
    from smile_marl.study.analysis import iqm

    per = [float(iqm(by_robots.norm[(e, "apodt")]) - iqm(by_robots.norm[(e, "ppo")])) for e in ENVS]
    assert by_robots.iqm_difference("apodt", "ppo")[0] == pytest.approx(np.mean(per), abs=1e-12)
    pool = lambda m: np.concatenate([by_runs.norm[(e, m)] for e in ENVS])  # noqa: E731
    pooled = float(iqm(pool("apodt")) - iqm(pool("ppo")))
    assert by_runs.iqm_difference("apodt", "ppo")[0] == pytest.approx(pooled, abs=1e-12)
    assert abs(pooled - np.mean(per)) > 1e-3  # the two weightings are different statistics
    agg = [float(iqm(by_robots.norm[(e, "apodt")])) for e in ENVS]
    assert by_robots.aggregate_iqm("apodt")[0] == pytest.approx(np.mean(agg), abs=1e-12)
    # P(a > b) is a mean over robots under either weighting
    assert by_runs.improvement("apodt", "ppo") == by_robots.improvement("apodt", "ppo")


def test_the_permutation_test_detects_an_effect_and_holds_its_size_under_the_null() -> None:
    spec = _with(permutations=999)
    h1, h2 = FIRST.hypotheses["H1"], FIRST.hypotheses["H2"]  # apodt > mappo; apodt vs ppo, 0.1
    clear = _Study(_runs({"ppo": 0.0, "mappo": 0.0, "apodt": 0.5}), spec)
    assert clear.permutation(h1) == pytest.approx(1 / 1000)  # no relabelling reaches it
    small = 0
    for i in range(40):  # no difference: p is ~uniform, so p < 0.05 in ~5% of the studies
        null = _Study(_runs({"ppo": 0.0, "mappo": 0.0, "apodt": 0.0}, spread=0.2, seed=i), spec)
        small += null.permutation(h1) < 0.05
    assert small <= 6, small
    # non-inferiority's null is a difference of -margin: 0.05 below is inside it, 0.3 is not
    inside = _Study(_runs({"ppo": 0.0, "apodt": -0.05}, spread=0.05), spec)
    outside = _Study(_runs({"ppo": 0.0, "apodt": -0.3}, spread=0.05), spec)
    assert inside.permutation(h2) < 0.01 and outside.permutation(h2) > 0.5


def test_holm_gates_a_supported_verdict() -> None:
    runs = _runs({"ppo": 0.0, "mappo": 0.0, "apodt": 0.5, "full_central": 0.0})
    family = ("H1", "H2", "H3")
    strict = _Study(runs, _with(correction="holm", confirmatory=family, permutations=999,
                                alpha=0.002))  # fmt: skip
    h = strict.hypotheses()
    ps = [h[k]["p"] for k in family]
    assert [h[k]["p_holm"] for k in family] == pytest.approx(holm(ps))
    for k in family:  # every interval says supported; min p 0.001, Holm-adjusted >= 0.002
        assert h[k]["interval_verdict"] == "supported" and h[k]["p"] == pytest.approx(1 / 1000)
        assert h[k]["p_holm"] >= 0.002 and h[k]["verdict"] == "inconclusive"
    assert "p" not in h["H4"] and "p" not in h["H5"]  # outside the family
    plain = _Study(runs, _with(correction="holm", confirmatory=family, permutations=999))
    assert all(plain.hypotheses()[k]["verdict"] == "supported" for k in family)  # alpha 0.05
    assert "p" not in Study(runs).hypotheses()["H1"]  # the first study's analysis: no test


def test_leaving_out_the_one_robot_that_carries_the_effect_changes_the_verdict() -> None:
    runs = _runs({"mappo": 0.0, "apodt": 0.0}, spread=0.1)
    runs = _shifted(runs, "swimmer", "apodt", 600.0)
    study = _Study(runs, _with(leave_one_robot_out=True, resamples=2000))
    h = study.hypotheses()
    loo = h["H1"]["leave_one_out"]
    assert set(loo) == set(ENVS)
    assert loo["swimmer"][1] != "supported"  # without swimmer there is no effect
    for e in ENVS:
        if e != "swimmer":  # swimmer's P = 1 lifts the mean of the others above 0.5
            assert loo[e][0][0] > h["H1"]["value"][0] - 0.2
    assert "leave_one_out" not in h["H4"] and "leave_one_out" in h["H5"]


def test_the_report_shows_holm_and_the_robot_left_out_when_its_study_registers_them(
    tmp_path,
) -> None:
    import json

    from smile_marl.study.report import write_report

    extra = ("weighting: robots\ncorrection: holm\nconfirmatory: [H1, H2]\npermutations: 999\n"
             "leave_one_robot_out: true\nresamples: 1000\n")  # fmt: skip
    first = (STUDY_DIR / "study.yml").read_text()
    pooling = next(line for line in first.splitlines() if line.startswith("  pooling:"))
    out = _study_folder(tmp_path / "study", first.replace(pooling + "\n", "") + extra)
    for r in _runs({"ppo": 0.0, "mappo": 0.0, "full_central": 0.1, "apodt": 0.3}):
        rec = {"env": r.env, "method": r.method, "seed": r.seed, "frames": 1003520,
               "final": {"mean": r.final, "std": 0.0, "episodes": 20, "returns": [r.final] * 20},
               "evals": [{"frames": 1003520, "final": True,
                          "returns": [r.final] * 20}]}  # fmt: skip
        (out / "runs" / f"{r.env}__{r.method}__{r.seed}.json").write_text(json.dumps(rec))
    text = write_report(out)
    assert "## Multiplicity: Holm across the confirmatory hypotheses" in text
    assert "| H1 | P(apodt > mappo) | supported | 0.0010 | 0.0020 | **supported** |" in text
    assert "## Sensitivity: one robot left out" in text
    section = text.split("## Sensitivity: one robot left out")[1].split("\n## ")[0]
    rows = {line.split(" | ")[0]: line for line in section.splitlines() if line.startswith("| H")}
    assert set(rows) == {"| H1", "| H2", "| H3", "| H5"}  # H4 is a graph test
    assert all(f"{e}: " in rows["| H1"] for e in ENVS) and rows["| H1"].count("(supported)") == 5
    assert "every robot weighs the same" in text
    plain = write_report(_one_run(tmp_path / "first"))
    assert "## Multiplicity" not in plain and "## Sensitivity" not in plain
