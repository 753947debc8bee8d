"""Run dirs written by smile_marl 0.1: refused in one line naming ``smile-upgrade``, which brings
them to 0.2's settings, keeping the old files, so that they resume to the same numbers."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from smile_marl.algos import train
from smile_marl.runs import legacy
from smile_marl.runs.checkpoint import load_checkpoint, save_checkpoint
from smile_marl.runs.run_config import read_config, write_config
from smile_marl.runs.upgrade import main, upgrade_run
from tests.runs.helpers import metric_rows


def _as_0_1(cfg: dict) -> dict:
    """A 0.2 config as 0.1 wrote it: the critic and predictor_lr under doi, and no plugins,
    collector, env.partition or algo.loss."""
    old = copy.deepcopy(cfg)
    old["doi"]["critic"] = old["algo"]["model"].pop("critic")
    old["doi"]["predictor_lr"] = old["algo"].pop("predictor_lr")
    for key in ("plugins", "collector"):
        old.pop(key)
    old["env"].pop("partition")
    old["algo"].pop("loss")
    return old


def test_a_0_1_config_is_recognised_and_upgraded_to_what_0_2_composes(tiny_cfg) -> None:
    for doi in ("none", "apodt"):
        now = OmegaConf.to_container(tiny_cfg(f"doi={doi}"), resolve=True)
        assert legacy.legacy_reason(now) is None
        old = _as_0_1(now)
        assert "doi.critic" in legacy.legacy_reason(old)
        assert legacy.upgrade_config(old) == now
        assert "critic" in old["doi"]  # the input is left as it was
    # a 0.1 run from before predictor_lr was a setting ran with 1e-3
    now = OmegaConf.to_container(tiny_cfg("doi=podt"), resolve=True)
    old = copy.deepcopy(now)
    del old["algo"]["predictor_lr"]
    assert legacy.legacy_reason(old) == "no algo.predictor_lr"
    assert legacy.upgrade_config(old)["algo"]["predictor_lr"] == 1e-3 == now["algo"]["predictor_lr"]


def test_a_0_1_cem_config_loses_the_on_policy_keys_its_group_carried(tiny_cfg) -> None:
    now = OmegaConf.to_container(tiny_cfg("algo=cem", "env.view=robot", "doi=none"), resolve=True)
    ppo = OmegaConf.to_container(tiny_cfg("env.view=robot", "doi=none"), resolve=True)
    old = copy.deepcopy(now)
    old["algo"] = {**ppo["algo"], **now["algo"]}  # 0.1's cem.yaml: ppo.yaml's keys, then its own
    assert legacy.legacy_reason(old) == (
        "algo.loss=cem with the on-policy keys its group no longer holds"
    )
    assert legacy.upgrade_config(old) == now


def _cut_run(tiny_cfg, run_dir: Path, monkeypatch) -> None:
    """A tiny PODT run on Hopper, killed after its second iteration's checkpoint."""
    from smile_marl.algos import skeleton

    real, calls = skeleton.RunSkeleton.checkpoint, {"n": 0}

    def dies_after_two(self, *args, **kwargs):
        real(self, *args, **kwargs)
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt

    monkeypatch.setattr(skeleton.RunSkeleton, "checkpoint", dies_after_two)
    with pytest.raises(KeyboardInterrupt):
        train.run(tiny_cfg("env=hopper", "doi=podt", run_dir=run_dir))
    monkeypatch.setattr(skeleton.RunSkeleton, "checkpoint", real)


@pytest.mark.integration
def test_a_0_1_run_dir_is_refused_then_upgraded_and_resumes_to_the_same_run(
    tiny_cfg, tmp_path, monkeypatch, capsys
) -> None:
    full = train.run(tiny_cfg("env=hopper", "doi=podt", run_dir=tmp_path / "full"))
    run_dir = tmp_path / "cut"
    _cut_run(tiny_cfg, run_dir, monkeypatch)
    # as 0.1 wrote it
    write_config(run_dir / "config.yaml", _as_0_1(read_config(run_dir / "config.yaml")))
    ck = load_checkpoint(run_dir / "checkpoint.pt")
    save_checkpoint({**ck, "config": _as_0_1(ck["config"])}, run_dir / "checkpoint.pt")
    old = {n: (run_dir / n).read_bytes() for n in ("config.yaml", "checkpoint.pt", "metrics.csv")}

    with pytest.raises(ValueError) as err:
        train.run(tiny_cfg("env=hopper", "doi=podt", "resume=true", run_dir=run_dir))
    msg = str(err.value)
    assert "\n" not in msg and "smile_marl 0.1" in msg and "doi.critic" in msg
    assert msg.endswith(f"smile-upgrade {run_dir}")
    assert {n: (run_dir / n).read_bytes() for n in old} == old  # the refusal wrote nothing

    main([str(run_dir)])
    assert "upgraded config.yaml, checkpoint.pt" in capsys.readouterr().out
    (kept,) = (run_dir / "replaced").iterdir()
    assert {n: (kept / n).read_bytes() for n in ("config.yaml", "checkpoint.pt")} == {
        n: old[n] for n in ("config.yaml", "checkpoint.pt")
    }
    assert (run_dir / "metrics.csv").read_bytes() == old["metrics.csv"]
    assert upgrade_run(run_dir) == []  # already 0.2's

    resumed = train.run(tiny_cfg("env=hopper", "doi=podt", "resume=true", run_dir=run_dir))
    assert resumed["returns"] == full["returns"]
    assert metric_rows(run_dir) == metric_rows(tmp_path / "full")


def test_smile_upgrade_refuses_what_is_not_a_run_dir(tmp_path, capsys) -> None:
    with pytest.raises(SystemExit) as exit_:
        main([str(tmp_path)])
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"smile-upgrade: run dir '{tmp_path}': holds no run (no config.yaml, no "
                   "checkpoint.pt)"]  # fmt: skip
    with pytest.raises(ValueError, match="not a folder"):
        upgrade_run(tmp_path / "missing")
