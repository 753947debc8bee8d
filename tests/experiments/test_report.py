"""Aggregation on synthetic run dirs: the CSV, bootstrap CIs, paired comparisons, plots."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("torchrl")

from smile_marl.experiments.report import collect, final_ci, write_results


def _fake_run(
    root: Path, env: str, method: str, seed: int, final: float, *, done=True, total=1_000_000
) -> None:
    d = root / f"{env}__{method}__{seed}"
    d.mkdir(parents=True)
    frames = np.arange(1, 11) * (total // 10)
    with open(d / "metrics.csv", "w", newline="") as f:
        w = csv.writer(f)
        cols = ["iteration", "frames", "charts/episodic_return", "charts/SPS", "time/update"]
        w.writerow([*cols, "doi/row_entropy"])
        for i, fr in enumerate(frames if done else frames[:4]):
            ret = "" if i == 0 else final * fr / frames[-1]
            entropy = 0.0 if method in ("ppo", "ippo") else 1.0 - 0.05 * i  # no graph: 0
            w.writerow([i + 1, fr, ret, 1000 + seed, 0.5, entropy])
    if done:
        ev = {"frames": int(frames[-1]), "mean": final, "std": 1.0, "returns": [final] * 5}
        (d / "eval.json").write_text(json.dumps(ev))


def test_tables_cis_and_files(tmp_path: Path) -> None:
    root = tmp_path / "runs"
    for s, v in enumerate([1000.0, 1200.0, 1400.0]):
        _fake_run(root, "hopper", "apodt", s, v)
        _fake_run(root, "hopper", "ppo", s, v - 100)  # apodt wins every pair by 100
    _fake_run(root, "hopper", "ippo", 0, 500.0)
    _fake_run(root, "hopper", "ippo", 1, 0.0, done=False)
    (root / "not_a_run").mkdir()
    results = collect(root)
    assert len(results) == 8 and sum(r.finished for r in results) == 7
    out = tmp_path / "results"
    text = write_results(results, out, methods_order=["ppo", "ippo", "apodt"])

    rows = list(csv.DictReader(open(out / "final_returns.csv")))
    assert len(rows) == 7 and set(rows[0]) == {"env", "method", "seed", "frames", "return"}
    assert {(r["method"], r["seed"]) for r in rows} >= {("ippo", "0"), ("apodt", "2")}
    assert (
        float(next(r for r in rows if r["method"] == "apodt" and r["seed"] == "1")["return"])
        == 1200
    )
    assert (out / "curves" / "hopper__ippo__0.csv").is_file()
    assert not (out / "curves" / "hopper__ippo__1.csv").exists()  # finished runs only
    for name in ("curves_hopper.png", "final_returns.png", "README.md"):
        assert (out / name).stat().st_size > 1000

    mean, lo, hi = final_ci([1000.0, 1200.0, 1400.0])
    assert mean == pytest.approx(1200.0) and 1000 <= lo < 1200 < hi <= 1400
    assert "| hopper | apodt | 3 | 1.0M | 1200 [" in text
    assert "| hopper | ippo | 1 | 1.0M | 500 [–, –] |" in text
    # paired by seed: a constant difference of 100, apodt better on every seed
    assert "| hopper | ppo | 3 | 1.0M | 100 [100, 100] | 1.00 |" in text
    assert "Paired by seed" in text
    # the return at fixed budgets comes from the training curve
    assert "| 1400 |" in text or "1400" in text.split("apodt")[1]
    # the DoI row entropy at the end: the finished runs' last value; blank without a graph
    apodt_row = next(
        line for line in text.splitlines() if line.startswith("| hopper | apodt | 3 |")
    )
    ppo_row = next(line for line in text.splitlines() if line.startswith("| hopper | ppo | 3 |"))
    assert apodt_row.endswith("| 0.55 |") and ppo_row.endswith("|  |")


def test_a_method_on_another_budget_says_so(tmp_path: Path) -> None:
    """DDPG's rows end at 300k frames: the tables and the final-return chart say so, the paired
    table names both budgets, and the `at Nk` columns compare it at equal frames."""
    root = tmp_path / "runs"
    for s in range(2):
        _fake_run(root, "hopper", "apodt", s, 1000.0 + s)
        _fake_run(root, "hopper", "ddpg", s, 900.0, total=300_000)
    text = write_results(collect(root), tmp_path / "out", methods_order=["ddpg", "apodt"])
    ddpg = next(line for line in text.splitlines() if line.startswith("| hopper | ddpg |"))
    cells = [c.strip() for c in ddpg.split("|")[1:-1]]
    assert cells[3] == "300k" and cells[4].startswith("900 [")
    at_250k, at_500k = cells[5], cells[6]
    assert at_250k != "–" and at_500k == "–"  # its curve ends at 300k
    assert "| hopper | apodt | 2 | 1.0M |" in text
    assert "| hopper | ddpg | 2 | 1.0M vs 300k | 100 [" in text


def test_curves_draw_the_grid_methods_only(tmp_path: Path, monkeypatch) -> None:
    from smile_marl.experiments import report

    root = tmp_path / "runs"
    for m in ("ppo", "apodt", "apodt_probe"):
        _fake_run(root, "hopper", m, 0, 100.0)
    seen = []
    monkeypatch.setattr(report, "_plots", lambda *a: seen.append(a[6]))
    order = ["ppo", "apodt", "apodt_probe"]
    text = write_results(
        collect(root), tmp_path / "o", methods_order=order, curve_methods=order[:2]
    )
    assert seen[-1] == ["ppo", "apodt"] and "| hopper | apodt_probe |" in text  # tables: all
    write_results(collect(root), tmp_path / "o", methods_order=order, curve_methods=["sac"])
    assert seen[-1] == order  # none of them ran: every method
    write_results(collect(root), tmp_path / "o", methods_order=order)
    assert seen[-1] == order


def test_frames_labels() -> None:
    from smile_marl.experiments.report import _fmt_frames

    assert _fmt_frames([1_003_520, 1_040_425]) == "1.0M"
    assert _fmt_frames([300_000]) == "300k"
    assert _fmt_frames([300_000, 1_000_064]) == "300k–1.0M"
    assert _fmt_frames([2_000_000]) == "2.0M"


def test_colours_stay_distinct_past_twenty_methods() -> None:
    from smile_marl.experiments.report import _colours

    order = [f"m{i}" for i in range(21)]
    drawn = order[::2][:10]  # the grid's methods, interleaved with probes
    c = _colours(order, drawn)
    assert set(c) == set(order)
    assert len({str(v) for v in c.values()}) == 21
    assert [c[m] for m in drawn] == [f"C{i}" for i in range(10)]  # curves keep the default cycle


def test_ci_edge_cases() -> None:
    assert all(np.isnan(x) for x in final_ci([]))
    m, lo, hi = final_ci([5.0])
    assert m == 5.0 and np.isnan(lo) and np.isnan(hi)
    m, lo, hi = final_ci([3.0, 3.0, 3.0])
    assert m == lo == hi == 3.0


def test_bad_root(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"runs root .*: not a folder"):
        collect(tmp_path / "missing")


def test_reading_survives_regeneration(tmp_path: Path) -> None:
    root = tmp_path / "runs"
    _fake_run(root, "hopper", "ppo", 0, 10.0)
    out = tmp_path / "results"
    write_results(collect(root), out)
    md = out / "README.md"
    md.write_text(md.read_text().replace("(to write)", "PPO wins, frankly."))
    _fake_run(root, "hopper", "ppo", 1, 20.0)
    write_results(collect(root), out)
    text = md.read_text()
    assert "PPO wins, frankly." in text and "| hopper | ppo | 2 |" in text
    assert "Paired by seed" not in text  # no apodt runs: nothing to compare with it
    assert "![hopper](curves_hopper.png)" in text


def test_published_runs_survive_a_fresh_checkout(tmp_path: Path) -> None:
    """A report keeps what an earlier report published when ``runs/`` no longer holds it
    (a fresh clone), and a new run of the same name replaces the published row."""
    root, out = tmp_path / "runs", tmp_path / "results"
    _fake_run(root, "hopper", "ppo", 0, 10.0)
    _fake_run(root, "hopper", "ppo", 1, 20.0)
    write_results(collect(root), out)
    first = list(csv.DictReader(open(out / "curves" / "hopper__ppo__0.csv")))
    assert set(first[0]) == {"frames", "episodic_return", "sps", "update_s", "doi_row_entropy"}
    assert first[1]["sps"] == "1000.0" and first[1]["update_s"] == "0.5000"
    assert first[1]["doi_row_entropy"] == "0.0000"

    fresh = tmp_path / "fresh_runs"  # the clone: an empty runs root (not even a folder)
    _fake_run(fresh, "hopper", "ppo", 1, 99.0)  # seed 1 rerun here, seed 0 only published
    _fake_run(fresh, "hopper", "ppo", 2, 30.0, done=False)
    results = collect(fresh, published=out)
    by = {r.name: r for r in results}
    assert sorted(by) == ["hopper__ppo__0", "hopper__ppo__1", "hopper__ppo__2"]
    assert by["hopper__ppo__0"].eval == {"mean": 10.0, "frames": 1_000_000}
    assert by["hopper__ppo__0"].sps[1] == 1000.0  # the published curve, costs included
    assert by["hopper__ppo__1"].eval["mean"] == 99.0  # the run dir wins
    text = write_results(results, out)
    rows = {(r["seed"], r["return"]) for r in csv.DictReader(open(out / "final_returns.csv"))}
    assert rows == {("0", "10.0000"), ("1", "99.0000")}
    assert "| hopper | ppo | 2 |" in text
    assert not (out / "curves" / "hopper__ppo__2.csv").exists()  # in progress: not published
    assert collect(tmp_path / "nothing", published=tmp_path / "nothing_either") == []

    (out / "final_returns.csv").write_text("env,method\nhopper,ppo\n")
    with pytest.raises(ValueError, match="expected columns"):
        collect(fresh, published=out)


def test_title_and_source_head_the_readme(tmp_path: Path) -> None:
    root = tmp_path / "runs"
    _fake_run(root, "hopper", "ppo", 0, 10.0)
    out = tmp_path / "results"
    write_results(collect(root), out, title="Tuning run", source="`my grid`")
    first, _, second = (out / "README.md").read_text().splitlines()[:3]
    assert first == "# Tuning run" and second.startswith(
        "Generated by `smile-grid report` from the runs of `my grid`;"
    )


def test_a_fresh_clone_regenerates_the_same_report(tmp_path: Path) -> None:
    """The report from the run dirs and the one from what it published alone (a fresh clone's
    empty runs root) are the same files: finished runs only, numbers as published."""
    import shutil

    root, out = tmp_path / "runs", tmp_path / "results"
    rng = np.random.default_rng(0)
    for method in ("ppo", "apodt"):
        for seed in range(3):
            _fake_run(root, "hopper", method, seed, float(rng.uniform(500, 3000)))
    _fake_run(root, "hopper", "apodt", 3, 1.0, done=False)  # in progress
    for d in root.iterdir():  # costs with more digits than curves/ keeps
        rows = list(csv.reader(open(d / "metrics.csv")))
        for r in rows[1:]:
            r[3], r[4] = f"{rng.uniform(900, 1100):.6f}", f"{rng.uniform(0.001, 0.009):.7f}"
        csv.writer(open(d / "metrics.csv", "w", newline="")).writerows(rows)
    out.mkdir()
    (out / "curves").mkdir()
    (out / "curves" / "hopper__cem__0.csv").write_text("frames\n")  # a stale curve
    write_results(collect(root, published=out), out)
    assert not (out / "curves" / "hopper__cem__0.csv").exists()
    assert not (out / "curves" / "hopper__apodt__3.csv").exists()

    clone = tmp_path / "clone"
    shutil.copytree(out, clone)
    write_results(collect(tmp_path / "empty", published=clone), clone)
    for f in sorted(p.relative_to(out) for p in out.rglob("*") if p.is_file()):
        assert (clone / f).read_bytes() == (out / f).read_bytes(), f


@pytest.mark.parametrize(
    ("row", "needle"),
    [
        ("hopper,ppo,0,512,nan", "line 3: return 'nan': expected a finite number"),
        ("hopper,ppo,0,512,inf", "return 'inf'"),
        ("hopper,ppo,0,512,", "return ''"),
        ("hopper,ppo,x,512,1.0", "line 3: seed 'x'"),
        ("hopper,ppo,0,-5,1.0", "frames '-5'"),
        ("hopper,../x,0,512,1.0", "method '../x'"),
        ("hopper,ppo,0,512", "expected 5 columns"),
    ],
)
def test_a_malformed_results_row_is_an_error_naming_it(tmp_path: Path, row: str, needle) -> None:
    from smile_marl.experiments.report import published_rows

    out = tmp_path / "results"
    out.mkdir()
    header = "env,method,seed,frames,return\nhopper,ippo,0,512,3.0\n"
    (out / "final_returns.csv").write_text(header + row + "\n")
    with pytest.raises(ValueError) as err:
        published_rows(out)
    assert needle in str(err.value) and "final_returns.csv" in str(err.value)
    with pytest.raises(ValueError, match=r"final_returns\.csv"):
        collect(tmp_path / "runs", published=out)  # the report and the grid read it the same way


def test_an_unreadable_eval_json_is_named(tmp_path: Path) -> None:
    _fake_run(tmp_path, "hopper", "ppo", 0, 1.0)
    (tmp_path / "hopper__ppo__0" / "eval.json").write_text("{broken")
    with pytest.raises(ValueError, match=r"eval file .*hopper__ppo__0/eval.json.*unreadable"):
        collect(tmp_path)
