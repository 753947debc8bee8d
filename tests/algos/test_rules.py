"""The learning-rule registry: algo.loss selects a registered rule, a user's rule trains in a
run dir the trainer opened for it, and bad registrations and names are clear errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

pytest.importorskip("torchrl")

from smile_marl.algos import rules, train
from smile_marl.algos.rules import LearningRule, get_rule, register_rule, rule_names


def test_the_built_in_rules() -> None:
    assert rule_names()[:10] == ["ppo", "a2c", "reinforce", "happo", "cem", "ddpg", "td3", "sac",
                                 "matd3", "masac"]  # fmt: skip
    assert get_rule("cem").views == ("robot",) and not get_rule("ddpg").acting_policy
    assert get_rule("happo").on_policy and get_rule("happo").views == ("joints",)
    for rule in ("matd3", "masac"):  # smile-explain reads their actors
        assert get_rule(rule).acting_policy and get_rule(rule).build_acting is not None
        assert not get_rule(rule).on_policy and get_rule(rule).views == ("joints",)
    assert get_rule("ppo").views == ("joints", "robot") and get_rule("a2c").acting_policy
    with pytest.raises(ValueError, match=r"algo\.loss: expected one of \['ppo', 'a2c'.*'nope'"):
        get_rule("nope")


def test_bad_registrations_are_refused_and_change_nothing() -> None:
    before = rule_names()
    with pytest.raises(ValueError, match="'ppo' is already registered; pass replace=True"):
        register_rule(LearningRule("ppo", lambda cfg, s: None))
    with pytest.raises(ValueError, match="must be an identifier"):
        register_rule(LearningRule("my rule", lambda cfg, s: None))
    with pytest.raises(ValueError, match="views must be joints and/or robot"):
        register_rule(LearningRule("mine", lambda cfg, s: None, views=("legs",)))
    with pytest.raises(ValueError, match="expected a LearningRule"):
        register_rule("mine")  # type: ignore[arg-type]
    assert rule_names() == before and get_rule("ppo").prepare is rules._on_policy


@pytest.mark.integration
def test_a_registered_rule_trains_through_smile_train_in_its_own_run_dir(
    tiny_cfg, tmp_path: Path
) -> None:
    """A rule with a schema of its own and no config file: ``algo=schema/<name>`` composes its
    group from the schema alone, and ``s.algo`` is the schema's instance."""
    from dataclasses import dataclass

    from smile_marl.algos.rule_configs import RuleConfig
    from smile_marl.algos.schema import setting

    @dataclass(kw_only=True)
    class ConstantConfig(RuleConfig):
        value: float = setting(1.0, low=0.0)

    seen: dict = {}

    def prepare(cfg, s):
        assert isinstance(s.algo, ConstantConfig)
        seen["prepared_before_the_dir_opened"] = not (tmp_path / "run").exists()

        def start(opened):
            seen["run_dir"] = opened.run_dir
            opened.write_config()  # config.yaml and provenance.jsonl, as every rule does
            (opened.run_dir / "eval.json").write_text(json.dumps({"mean": 1.0}))
            return {"mean": s.algo.value, "rule": s.loss}

        return start

    register_rule(LearningRule("constant", prepare, views=("joints",), schema=ConstantConfig))
    try:
        with pytest.raises(ValueError, match=r"config algo\.value: expected a number >= 0"):
            train.run(tiny_cfg("algo=schema/constant", "algo.value=-1"))
        summary = train.run(tiny_cfg("algo=schema/constant"))
        assert summary == {"mean": 1.0, "rule": "constant"}
        assert seen == {"prepared_before_the_dir_opened": True, "run_dir": tmp_path / "run"}
        assert (tmp_path / "run" / "config.yaml").exists()
        with pytest.raises(ValueError, match="already holds a run"):  # the skeleton's checks
            train.run(tiny_cfg("algo=schema/constant"))
        with pytest.raises(ValueError, match=r"env\.view: expected joints with algo=constant"):
            train.run(tiny_cfg("algo=schema/constant", "env.view=robot", "doi=none",
                               run_dir=tmp_path / "robot"))  # fmt: skip
        assert not (tmp_path / "robot").exists()  # refused before the dir was made
        cfg = tiny_cfg("algo=schema/constant", run_dir=tmp_path / "gone")
    finally:
        rules._RULES.pop("constant")
    with pytest.raises(ValueError, match=r"algo\.loss: expected one of"):
        train.run(cfg)


def test_minibatch_update_is_one_iterations_update(tiny_cfg) -> None:
    """The named update: s.epochs x ceil(frames / minibatch) optimiser steps with PPO's
    statistics per minibatch (and A-PODT's alignment loss); it changes the parameters, and the
    same inputs and generator state give the same update, bit for bit."""
    import math

    import torch

    from smile_marl.algos.build import build_modules, make_training_env
    from smile_marl.algos.config import derive
    from smile_marl.algos.on_policy import minibatch_update

    s = derive(tiny_cfg("doi=apodt", "env=hopper"))

    def once() -> tuple[dict, list, list]:
        torch.manual_seed(0)
        env = make_training_env(s)
        mods = build_modules(s, env)
        with torch.no_grad():
            batch = env.rollout(24, policy=mods.policy, break_when_any_done=False)  # [4, 24]
            mods.loss.value_estimator(
                batch,
                params=mods.loss.critic_network_params,
                target_params=mods.loss.target_critic_network_params,
            )
        params = list(mods.loss.parameters())
        before = [p.detach().clone() for p in params]
        optim = torch.optim.Adam(params, lr=1e-3)
        stats = minibatch_update(
            batch.reshape(-1), loss=mods.loss, optim=optim, params=params,
            coord=mods.coordination, s=s, generator=torch.Generator().manual_seed(5),
        )  # fmt: skip
        return stats, before, [p.detach().clone() for p in params]

    stats, before, after = once()
    steps = s.epochs * math.ceil(4 * 24 / s.minibatch_size)
    assert {k: len(v) for k, v in stats.items()} == dict.fromkeys(
        ("obj", "crit", "ent", "kl", "clip", "al"), steps
    )
    assert all(v == v for v in stats["obj"] + stats["al"])  # reported, not NaN
    assert any(not torch.equal(a, b) for a, b in zip(before, after))  # it learned something
    again, _, after2 = once()
    assert stats == again and all(torch.equal(a, b) for a, b in zip(after, after2))


@pytest.mark.integration
def test_an_on_policy_loss_of_ones_own_trains_in_the_on_policy_loop(tiny_cfg, tmp_path) -> None:
    """register_on_policy_loss: a TorchRL loss of the user's, with the whole on-policy loop."""
    from smile_marl.algos.rules import register_on_policy_loss

    built = []

    def wide_clip(policy, critic, ppo_cls, s):
        built.append(ppo_cls.__name__)
        return ppo_cls(policy, critic, clip_epsilon=0.5, loss_critic_type="l2")

    register_on_policy_loss("ppo_wide_clip", wide_clip)
    try:
        summary = train.run(tiny_cfg("algo.loss=ppo_wide_clip", "env=hopper", "doi=none",
                                     "algo.model.critic=centralized"))  # fmt: skip
        assert built == ["MAPPOLoss"] and summary["loss"] == "ppo_wide_clip"
        rows = (tmp_path / "run" / "metrics.csv").read_text().splitlines()
        assert len(rows) == 1 + 3  # three iterations of the usual loop, its metrics
        with pytest.raises(ValueError, match="already registered"):
            register_on_policy_loss("ppo_wide_clip", wide_clip)
        with pytest.raises(ValueError, match="build must be callable"):
            register_on_policy_loss("other", None)  # type: ignore[arg-type]
    finally:
        rules._RULES.pop("ppo_wide_clip", None)
