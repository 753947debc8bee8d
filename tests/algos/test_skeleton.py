"""The run skeleton: checkpoint and resume over components, the evaluation schedule, rows."""

from __future__ import annotations

import csv
import json
import random

import numpy as np
import pytest

from smile_marl.algos.config import derive
from smile_marl.algos.skeleton import (
    NumpyGenerator,
    NumpyGlobalRNG,
    PythonRNG,
    RunSkeleton,
    StateHooks,
    TorchGenerator,
    TorchRNG,
    seed_run,
)
from smile_marl.runs.checkpoint import load_checkpoint
from smile_marl.runs.metrics import METRICS
from smile_marl.runs.run_dir import open_run

pytestmark = pytest.mark.torchrl


class Counter:
    """A component that records the order it was loaded in."""

    def __init__(self, log: list[str], name: str) -> None:
        self.value, self.log, self.name = 0, log, name

    def state_dict(self) -> dict[str, int]:
        return {"value": self.value}

    def load_state_dict(self, state: dict[str, int]) -> None:
        self.log.append(self.name)
        self.value = state["value"]


def _open(tiny_cfg, run_dir, *overrides):
    cfg = tiny_cfg(
        "env=hopper", "env.view=robot", "doi=none", "algo=cem", *overrides, run_dir=run_dir
    )
    s = derive(cfg)
    return open_run(cfg, s), s


def _toy_run(opened, s, log, *, iterations, stop_after=None, evaluated=None):
    """A learning rule that counts: each iteration adds 100 frames and 1 to each component."""
    a, b = Counter(log, "a"), Counter(log, "b")
    evaluated = [] if evaluated is None else evaluated

    def evaluate(frames):
        evaluated.append(frames)
        return {"env": s.env_id, "method": "toy", "loss": "toy", "view": s.view, "seed": s.seed,
                "frames": frames, "episodes": 1, "mean": float(a.value), "std": 0.0,
                "returns": [float(a.value)]}  # fmt: skip

    run = RunSkeleton(
        opened, s, components={"b": b, "none": None, "a": a}, evaluate=evaluate,
        metadata={"loss": "toy"},
    )  # fmt: skip
    while run.iteration < iterations:
        if stop_after is not None and run.iteration == stop_after:
            opened.lock.release()
            return run, a, b
        a.value += 1
        b.value += 1
        run.end_iteration(
            {"charts/episodic_return": float(a.value), "time/collect": 0.0},
            frames=run.frames + 100, seconds=0.5, last=run.iteration + 1 == iterations,
            sps=200.0, last_return=None, iterations=iterations,
        )  # fmt: skip
    result = run.finish()
    opened.lock.release()
    return result, a, b


def test_a_fresh_run_checkpoints_first_then_logs_evaluates_and_finishes(tiny_cfg, tmp_path):
    opened, s = _open(
        tiny_cfg, tmp_path / "r", "algo.eval.every=200", "algo.checkpoint_every=2", "progress=false"
    )
    ck_path = opened.checkpoint_path
    evaluated: list[int] = []
    result, _, _ = _toy_run(opened, s, [], iterations=5, evaluated=evaluated)
    # evaluations where a multiple of 200 frames was passed, and at the last iteration (final)
    assert evaluated == [200, 400, 500]
    rows = list(csv.DictReader(open(tmp_path / "r" / "metrics.csv")))
    assert list(rows[0]) == list(METRICS)
    assert [r["iteration"] for r in rows] == ["1", "2", "3", "4", "5"]
    assert [r["eval/return_mean"] for r in rows] == ["", "2", "", "4", "5"]
    assert [r["time"] for r in rows] == ["0.5", "1", "1.5", "2", "2.5"]
    evals = [json.loads(line) for line in open(tmp_path / "r" / "evals.jsonl")]
    assert [(e["iteration"], e["frames"], e["final"]) for e in evals] == [
        (2, 200, False), (4, 400, False), (5, 500, True)
    ]  # fmt: skip
    assert json.loads((tmp_path / "r" / "eval.json").read_text()) == result
    assert result["mean"] == 5.0  # the final evaluation is the last iteration's, not a new one
    ck = load_checkpoint(ck_path)
    assert (ck["iteration"], ck["frames"], ck["elapsed"]) == (5, 500, 2.5)
    assert ck["a"] == {"value": 5} and ck["b"] == {"value": 5} and ck["none"] is None
    assert ck["loss"] == "toy" and ck["env_id"] == s.env_id and ck["config"]["seed"] == s.seed


def test_a_run_dir_holds_a_checkpoint_before_its_first_iteration(tiny_cfg, tmp_path):
    opened, s = _open(tiny_cfg, tmp_path / "r", "progress=false")
    _toy_run(opened, s, [], iterations=3, stop_after=0)
    ck = load_checkpoint(tmp_path / "r" / "checkpoint.pt")
    assert (ck["iteration"], ck["frames"], ck["a"]) == (0, 0, {"value": 0})
    assert (tmp_path / "r" / "config.yaml").exists()


def test_resume_loads_components_in_order_and_continues_the_counters(tiny_cfg, tmp_path):
    over = ("algo.checkpoint_every=1", "progress=false", "algo.eval.every=100")
    opened, s = _open(tiny_cfg, tmp_path / "full", *over)
    full, *_ = _toy_run(opened, s, [], iterations=4)

    opened, s = _open(tiny_cfg, tmp_path / "cut", *over)
    _toy_run(opened, s, [], iterations=4, stop_after=2)
    log: list[str] = []
    opened, s = _open(tiny_cfg, tmp_path / "cut", *over, "resume=true")
    resumed, a, b = _toy_run(opened, s, log, iterations=4)
    assert log == ["b", "a"]  # the order given; the None component is never loaded
    assert a.value == b.value == 4 and resumed == full
    rows = list(csv.DictReader(open(tmp_path / "cut" / "metrics.csv")))
    assert [r["iteration"] for r in rows] == ["1", "2", "3", "4"]
    cut_evals = (tmp_path / "cut" / "evals.jsonl").read_text()
    assert cut_evals == (tmp_path / "full" / "evals.jsonl").read_text()


def test_a_checkpoint_without_a_components_state_is_refused_and_nothing_loaded(tiny_cfg, tmp_path):
    opened, s = _open(tiny_cfg, tmp_path / "r", "progress=false")
    _toy_run(opened, s, [], iterations=2, stop_after=1)
    opened, s = _open(tiny_cfg, tmp_path / "r", "progress=false", "resume=true")
    log: list[str] = []
    a, other = Counter(log, "a"), Counter(log, "other")
    with pytest.raises(ValueError, match=r"checkpoint .*checkpoint\.pt.*no state for \['other'\]"):
        RunSkeleton(opened, s, components={"a": a, "other": other}, evaluate=lambda f: {})
    assert log == [] and a.value == 0
    opened.lock.release()


def test_component_names_may_not_shadow_the_counters_or_metadata(tiny_cfg, tmp_path):
    opened, s = _open(tiny_cfg, tmp_path / "r")
    for components, metadata in (({"frames": Counter([], "x")}, None),
                                 ({"x": Counter([], "x")}, {"x": 1})):  # fmt: skip
        with pytest.raises(ValueError, match=r"component names .* are taken"):
            RunSkeleton(opened, s, components=components, evaluate=lambda f: {},
                        metadata=metadata)  # fmt: skip
    opened.lock.release()
    assert not (tmp_path / "r" / "checkpoint.pt").exists()  # refused before anything was written


def test_rng_components_round_trip(tiny_cfg, tmp_path):
    import torch

    s = derive(tiny_cfg("env=hopper", "env.view=robot", "doi=none", "algo=cem", "seed=7"))
    seed_run(s)
    gen, rng = torch.Generator().manual_seed(3), np.random.default_rng(3)
    parts = [TorchRNG(), NumpyGlobalRNG(), PythonRNG(), TorchGenerator(gen), NumpyGenerator(rng)]
    states = [p.state_dict() for p in parts]

    def draw():
        return (torch.rand(2).tolist(), np.random.rand(2).tolist(), random.random(),  # noqa: NPY002
                torch.rand(2, generator=gen).tolist(), rng.random(2).tolist())  # fmt: skip

    first = draw()
    for p, st in zip(parts, states):
        p.load_state_dict(st)
    assert draw() == first
    box = {"v": 1}
    hooks = StateHooks(lambda: box["v"], lambda v: box.update(v=v))
    hooks.load_state_dict(hooks.state_dict() + 1)
    assert box["v"] == 2


def test_seed_run_seeds_every_global_rng(tiny_cfg):
    import torch

    s = derive(tiny_cfg("env=hopper", "env.view=robot", "doi=none", "algo=cem", "seed=11"))
    seed_run(s)
    a = (torch.rand(1).item(), np.random.rand(), random.random())  # noqa: NPY002
    seed_run(s)
    assert (torch.rand(1).item(), np.random.rand(), random.random()) == a  # noqa: NPY002
    assert torch.get_num_threads() == s.threads
