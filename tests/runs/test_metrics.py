"""metrics.csv: the shared columns, then a rule's or DoI method's own (namespaced, declared when
it registers); a resume keeps the columns it started with."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from smile_marl.runs.metrics import METRICS, MetricLogger, check_metric_names


def _logger(run_dir: Path, *, resume: bool = False, extra: tuple[str, ...] = ()) -> MetricLogger:
    return MetricLogger(run_dir, {"backend": "csv"}, run_name="r", config={}, resume=resume,
                        extra=extra)  # fmt: skip


def test_own_metrics_are_columns_after_the_shared_ones(tmp_path: Path) -> None:
    log = _logger(tmp_path, extra=("my_rule/step_norm",))
    log.log({"iteration": 1, "frames": 10, "my_rule/step_norm": 0.5})
    log.log({"iteration": 2, "frames": 20})
    rows = list(csv.reader(open(tmp_path / "metrics.csv")))
    assert rows[0] == [*METRICS, "my_rule/step_norm"]
    assert rows[1][-1] == "0.5" and rows[2][-1] == ""
    with pytest.raises(ValueError, match=r"unknown metric\(s\) \['my_rule/other'\].*metrics="):
        log.log({"iteration": 3, "frames": 30, "my_rule/other": 1.0})
    assert len(list(csv.reader(open(tmp_path / "metrics.csv")))) == 3  # nothing written


def test_a_resume_keeps_the_columns_it_started_with(tmp_path: Path) -> None:
    _logger(tmp_path, extra=("my_rule/step_norm",)).log({"iteration": 1, "frames": 10})
    before = (tmp_path / "metrics.csv").read_bytes()
    _logger(tmp_path, resume=True, extra=("my_rule/step_norm",))  # the same: fine
    with pytest.raises(
        ValueError, match=r"columns differ from this run's \(\['my_rule/step_norm'\]\)"
    ):
        _logger(tmp_path, resume=True)  # the plugin's metric gone
    assert (tmp_path / "metrics.csv").read_bytes() == before


@pytest.mark.parametrize(
    ("names", "why"),
    [
        (("step_norm",), "must be named my_rule/<name>"),
        (("other_rule/x",), "must be named my_rule/<name>"),
        (("my_rule/a b",), "must be named"),
        (("my_rule/x", "my_rule/x"), "name one twice"),
        ("my_rule/x", "a tuple of names"),
    ],
)
def test_metric_names_are_in_their_own_namespace(names, why: str) -> None:
    with pytest.raises(ValueError, match=why):
        check_metric_names(names, namespace="my_rule/", who="learning rule 'my_rule'")
    assert check_metric_names(("my_rule/x", "my_rule/y/z"), namespace="my_rule/", who="r") == (
        "my_rule/x", "my_rule/y/z",
    )  # fmt: skip


def test_rules_and_methods_declare_them_when_they_register() -> None:
    pytest.importorskip("torch")
    from smile_marl import coordination
    from smile_marl.algos.rules import LearningRule, register_rule, rule_names

    before = rule_names()
    with pytest.raises(ValueError, match=r"learning rule 'mine': metric 'losses/x' must be named"):
        register_rule(LearningRule("mine", lambda cfg, s: None, metrics=("losses/x",)))
    assert rule_names() == before

    class Odd(coordination.Independent):
        metrics = ("doi/other/x",)

    with pytest.raises(ValueError, match=r"method 'odd': metric 'doi/other/x' must be named"):
        coordination.register("odd", Odd)

    class Wrong(coordination.Independent):
        graph_kind = "sparse"

    with pytest.raises(ValueError, match=r"graph_kind must be one of \['learned', 'static'"):
        coordination.register("wrong", Wrong)
    assert "odd" not in coordination.METHODS and "wrong" not in coordination.METHODS
