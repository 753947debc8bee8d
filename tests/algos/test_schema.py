"""Settings schemas: a dataclass validates a config group in one line per mistake, and is the
node Hydra's ConfigStore composes the group from."""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest

pytest.importorskip("hydra")

from smile_marl.algos.schema import MISSING, setting, store, suggest, validate


@dataclass(kw_only=True)
class Inner:
    steps: int = setting(8, low=1)
    widths: list[int] = setting([64, 64])


@dataclass(kw_only=True)
class Group:
    name: str = setting(MISSING)
    learning_rate: float = setting(3e-4, low=0.0, open_low=True, high=1.0)
    kind: str = setting("a", choices=("a", "b"))
    on: bool = True
    path: str | None = None
    inner: Inner = field(default_factory=Inner)


def test_a_group_becomes_its_schemas_instance_with_defaults_for_absent_keys() -> None:
    g = validate(Group, {"name": "x", "learning_rate": 1, "inner": {"steps": 2}}, "algo")
    assert g == Group(name="x", learning_rate=1.0, inner=Inner(steps=2))
    assert isinstance(g.learning_rate, float) and g.inner.widths == [64, 64]
    assert validate(Group, {"name": "x", "path": None}, "algo").path is None


@pytest.mark.parametrize(
    ("node", "message"),
    [
        ({"name": "x", "learning_rat": 0.1},
         "config algo.learning_rat: unknown setting; did you mean algo.learning_rate?"),
        ({"name": "x", "lr": 0.1},
         "config algo.lr: unknown setting; did you mean algo.learning_rate?"),
        ({"name": "x", "zzz": 1}, "config algo.zzz: unknown setting; algo has ['algo.name'"),
        ({"name": "x", "inner": {"step": 1}},
         "config algo.inner.step: unknown setting; did you mean algo.inner.steps?"),
        ({}, "config algo.name: missing"),
        ({"name": "x", "learning_rate": 0},
         "config algo.learning_rate: expected a number in (0, 1], got 0"),
        ({"name": "x", "learning_rate": True}, "config algo.learning_rate: expected a number"),
        ({"name": "x", "learning_rate": float("nan")}, "expected a number"),
        ({"name": "x", "kind": "c"}, "config algo.kind: expected one of ['a', 'b'], got 'c'"),
        ({"name": "x", "on": "yes"},
         "config algo.on: expected a boolean (true or false), got 'yes'; write algo.on=true"),
        ({"name": "x", "on": 0}, "write algo.on=false"),
        ({"name": "x", "inner": {"steps": 0}}, "config algo.inner.steps: expected an int >= 1"),
        ({"name": "x", "inner": {"steps": 2.5}}, "config algo.inner.steps: expected an int >= 1"),
        ({"name": "x", "inner": {"widths": [64, 0]}},
         "config algo.inner.widths: expected a list of positive ints"),
        ({"name": "x", "inner": 3}, "config algo.inner: expected a group of settings, got 3"),
    ],
)  # fmt: skip
def test_every_mistake_is_one_line_naming_the_key(node: dict, message: str) -> None:
    with pytest.raises(ValueError) as err:
        validate(Group, node, "algo")
    assert message in str(err.value) and "\n" not in str(err.value)


def test_the_top_level_has_no_prefix_and_suggestions_go_both_ways() -> None:
    with pytest.raises(ValueError, match=r"^config nam: unknown setting; did you mean name\?$"):
        validate(Group, {"nam": "x"}, "")
    assert suggest("learning_rate", ["lr", "epochs"]) == ["lr"]
    assert suggest("lr", ["learning_rate", "epochs"]) == ["learning_rate"]


def test_a_schema_is_stored_with_hydras_config_store_as_its_groups_base() -> None:
    from hydra.core.config_store import ConfigStore
    from omegaconf import OmegaConf

    store("mygroup", "thing", Group, name="thing")
    node = ConfigStore.instance().load("mygroup/schema/thing.yaml").node
    assert OmegaConf.get_type(node) is Group and node.name == "thing"
    assert node.inner.steps == 8
