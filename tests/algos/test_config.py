"""The config tree: each rule's group holds its own keys; a key at smile_marl 0.1's place is
refused, naming its 0.2 place."""

from __future__ import annotations

import subprocess
import sys

import pytest
from omegaconf import OmegaConf

from smile_marl.algos.config import RunSettings, check_sections, derive
from smile_marl.algos.rule_configs import CEMConfig, DDPGConfig

pytestmark = pytest.mark.torchrl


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
    assert OmegaConf.get_type(cfg.algo) is {"cem": CEMConfig, "ddpg": DDPGConfig}[rule]
    s = derive(cfg)
    assert not s.on_policy and type(s) is RunSettings and not hasattr(s, "lr")
    assert isinstance(s.algo, {"cem": CEMConfig, "ddpg": DDPGConfig}[rule])
    plain = OmegaConf.to_container(cfg, resolve=True)
    plain["algo"]["lr"] = 1.0  # what a group of yours that says lr: 1 adds
    with pytest.raises(ValueError, match=r"config algo\.lr: unknown setting"):
        check_sections(plain)


@pytest.mark.integration
def test_an_on_policy_rule_needs_its_groups_settings(tiny_cfg, tmp_path) -> None:
    from smile_marl.algos import train

    cfg = tiny_cfg("algo=cem", "env.view=robot", "doi=none", run_dir=tmp_path / "r")
    plain = OmegaConf.to_container(cfg, resolve=True)
    plain["algo"]["loss"] = "ppo"  # PPO, named in a group that has none of its settings
    with pytest.raises(ValueError, match=r"config algo\.cem: unknown setting; algo has"):
        train.run(OmegaConf.create(plain))
    assert not (tmp_path / "r").exists()


@pytest.mark.integration
def test_smile_train_refuses_a_key_at_its_0_1_place_naming_the_new_one(tmp_path) -> None:
    out = subprocess.run(
        [sys.executable, "-m", "smile_marl.algos.train", "doi=none", "+doi.critic=centralized",
         f"run_dir={tmp_path / 'run'}"],
        capture_output=True, text=True, cwd=tmp_path, timeout=120,
    )  # fmt: skip
    assert out.returncode == 2, out.stderr[-2000:]
    assert out.stderr.strip().splitlines() == [
        "smile-train: config doi.critic: unknown setting; since smile_marl 0.2 it is "
        "algo.model.critic"
    ]
    assert not (tmp_path / "run").exists()


def test_a_doi_group_that_names_the_critic_is_refused(tiny_cfg) -> None:
    plain = OmegaConf.to_container(tiny_cfg("doi=none"), resolve=True)
    plain["doi"]["critic"] = "centralized"  # a plugin's doi/<method>.yaml written for 0.1
    with pytest.raises(ValueError, match=r"config doi\.critic: .* it is algo\.model\.critic$"):
        check_sections(plain)


def test_a_method_of_yours_composes_from_its_schema_alone(tiny_cfg) -> None:
    """coordination.register stores doi/schema/<name>: no config file, the config dataclass's
    defaults, doi.kwargs checked against its fields."""
    from dataclasses import dataclass

    from smile_marl import coordination

    @dataclass(kw_only=True)
    class HalfConfig(coordination.IndependentConfig):
        scale: float = 0.5

    class Half(coordination.Independent):
        config_cls = HalfConfig

    coordination.register("half", Half)
    try:
        s = derive(tiny_cfg("doi=schema/half"))
        assert (s.method, s.doi_kwargs) == ("half", {})
        with pytest.raises(
            ValueError, match=r"doi\.kwargs\.scal: .* did you mean doi\.kwargs\.scale"
        ):
            derive(tiny_cfg("doi=schema/half", "+doi.kwargs.scal=1"))
        assert derive(tiny_cfg("doi=schema/half", "+doi.kwargs.scale=1")).doi_kwargs == {"scale": 1}
    finally:
        coordination.METHODS.pop("half")
