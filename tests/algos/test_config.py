"""The config tree: each rule's group holds its own keys; keys that moved are read at their new
place, from commands, methods files and run dirs written before they moved."""

from __future__ import annotations

import copy
import subprocess
import sys

import pytest
from omegaconf import OmegaConf

from smile_marl.algos.config import (
    MOVED_KEYS,
    OnPolicySettings,
    RunSettings,
    check_known_keys,
    derive,
    moved_overrides,
    with_moved_keys,
)
from smile_marl.algos.run_dir import resume_changes

pytestmark = pytest.mark.torchrl


def test_moved_overrides_rename_only_the_moved_keys() -> None:
    assert moved_overrides(["doi.critic=centralized", "+doi.predictor_lr=0.01", "doi=none",
                            "doi.kwargs.tau=0.5", "--cfg", "job"]) == [
        "algo.model.critic=centralized", "+algo.predictor_lr=0.01", "doi=none",
        "doi.kwargs.tau=0.5", "--cfg", "job"]  # fmt: skip
    assert set(MOVED_KEYS) == {"doi.critic", "doi.predictor_lr"}


def test_a_saved_config_with_the_old_keys_reads_them_at_their_new_place() -> None:
    old = {"doi": {"method": "podt", "critic": "centralized", "predictor_lr": 0.01, "kwargs": {}},
           "algo": {"lr": 3e-4, "model": {"critic": "decentralized", "hidden": [64]}}}  # fmt: skip
    new = with_moved_keys(old)
    assert new["algo"]["model"]["critic"] == "centralized"  # the run's own value wins
    assert new["algo"]["predictor_lr"] == 0.01
    assert "critic" not in new["doi"] and "predictor_lr" not in new["doi"]
    assert old["doi"]["critic"] == "centralized"  # the input is left alone
    fresh = {"doi": {"method": "none"}, "algo": {"model": {"critic": "decentralized"}}}
    assert with_moved_keys(fresh) is fresh


def test_derive_reads_an_old_run_dirs_critic(tiny_cfg) -> None:
    cfg = OmegaConf.to_container(tiny_cfg("doi=none"), resolve=True)
    assert isinstance(derive(cfg), OnPolicySettings) and derive(cfg).critic == "decentralized"
    cfg["doi"]["critic"] = "centralized"  # as config.yaml said before the key moved
    cfg["doi"]["predictor_lr"] = 0.02
    s = derive(cfg)
    assert (s.critic, s.predictor_lr) == ("centralized", 0.02)


def test_a_resume_compares_an_old_run_at_the_new_keys(tiny_cfg) -> None:
    new = OmegaConf.to_container(tiny_cfg("doi=apodt"), resolve=True)
    old = OmegaConf.to_container(tiny_cfg("doi=apodt"), resolve=True)
    old["doi"]["critic"] = old["algo"]["model"].pop("critic")
    old["doi"]["predictor_lr"] = old["algo"].pop("predictor_lr")
    assert resume_changes(old, new) == {}
    old["doi"]["critic"] = "decentralized"
    assert resume_changes(old, new) == {"algo.model.critic": ("decentralized", "centralized")}


def test_the_critic_is_the_models_and_apodt_sets_its_tuned_one(tiny_cfg) -> None:
    for doi, critic in (("none", "decentralized"), ("podt", "decentralized"),
                        ("apodt", "centralized")):  # fmt: skip
        cfg = tiny_cfg(f"doi={doi}")
        assert cfg.algo.model.critic == critic and "critic" not in cfg.doi
        assert "predictor_lr" in cfg.algo and "predictor_lr" not in cfg.doi
    cfg = tiny_cfg("doi=apodt", "algo.model.critic=decentralized")  # the command line wins
    assert derive(cfg).critic == "decentralized"
    assert tiny_cfg("doi=apodt", "algo=a2c").algo.model.critic == "centralized"


@pytest.mark.parametrize("rule, own", [("cem", "cem"), ("ddpg", "ddpg")])
def test_cem_and_ddpg_groups_hold_their_own_keys_only(tiny_cfg, rule: str, own: str) -> None:
    cfg = tiny_cfg(f"algo={rule}", "env.view=robot", "doi=none")
    assert set(cfg.algo) == {"loss", "eval", "checkpoint_every", own}
    s = derive(cfg)
    assert not s.on_policy and type(s) is RunSettings and not hasattr(s, "lr")
    OmegaConf.set_struct(cfg, False)
    cfg.algo.lr = 1.0  # what `+algo.lr=1` adds
    with pytest.raises(ValueError, match=r"config algo\.lr: unknown setting"):
        check_known_keys(cfg, free=(f"algo.{own}",))


def test_an_on_policy_rule_needs_its_groups_settings(tiny_cfg, tmp_path) -> None:
    from smile_marl.algos import train

    cfg = tiny_cfg("algo=cem", "env.view=robot", "doi=none", run_dir=tmp_path / "r")
    OmegaConf.set_struct(cfg, False)
    cfg.algo.loss = "ppo"  # PPO, named in a group that has none of its settings
    with pytest.raises(ValueError, match=r"config algo: algo\.loss=ppo trains in the on-policy"):
        train.run(cfg)
    assert not (tmp_path / "r").exists()


def test_smile_train_reads_an_old_override_and_says_so(tmp_path) -> None:
    out = subprocess.run(
        [sys.executable, "-m", "smile_marl.algos.train", "doi=none", "doi.critic=centralized",
         "--cfg", "job"],
        capture_output=True, text=True, cwd=tmp_path, timeout=120,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    assert "doi.critic=centralized is now algo.model.critic=centralized" in out.stderr
    composed = OmegaConf.create(out.stdout)
    assert composed.algo.model.critic == "centralized" and "critic" not in composed.doi


def test_a_cem_run_saved_with_ppos_unread_keys_resumes(tiny_cfg) -> None:
    new = OmegaConf.to_container(tiny_cfg("algo=cem", "env.view=robot", "doi=none"), resolve=True)
    old = OmegaConf.to_container(tiny_cfg("env.view=robot", "doi=none"), resolve=True)
    old["algo"].update(copy.deepcopy(new["algo"]))  # cem.yaml: ppo.yaml's keys, then its own
    assert "num_envs" in old["algo"] and "num_envs" not in new["algo"]
    assert resume_changes(old, new) == {}
    old["algo"]["cem"]["population"] = 99  # a key CEM reads still counts
    assert resume_changes(old, new) == {"algo.cem.population": (99, 16)}


def test_a_doi_group_of_yours_that_names_the_critic_is_read_at_the_new_key(tiny_cfg) -> None:
    cfg = tiny_cfg("doi=none")
    OmegaConf.set_struct(cfg, False)
    cfg.doi.critic = "centralized"  # a plugin's doi/<method>.yaml written before the move
    check_known_keys(cfg)  # not an unknown setting
    assert derive(cfg).critic == "centralized"
