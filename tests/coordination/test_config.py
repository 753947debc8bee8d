"""Registry, config validation and bad input: a ValueError naming what was expected."""

from __future__ import annotations

from dataclasses import dataclass

import pytest
import torch
from tensordict import TensorDict

from smile_marl import coordination
from smile_marl.coordination.configs import SHIPPED

METHODS = coordination.METHODS  # (the registry: loading it registers the shipped methods)


def test_registered_methods() -> None:
    assert {"none", "full", "physical", "attention", "podt", "apodt"} <= set(METHODS)
    # the torch-free table of the shipped methods' configs is the registry's
    assert {name: METHODS[name].config_cls for name in SHIPPED} == SHIPPED
    assert coordination.config_class("podt") is coordination.PODTConfig
    assert coordination.config_class("nope") is None
    assert coordination.method_names() == sorted(METHODS)


@pytest.mark.integration
def test_the_package_and_its_configs_import_no_torch() -> None:
    """``import smile_marl.coordination`` and a shipped method's config need no torch (so that
    ``smile-train`` answers a ``doi.kwargs`` typo without loading it; the first use of a module
    name loads the registry: test_registered_methods)."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from smile_marl import coordination\n"
        "cfg = coordination.config_class('apodt')(n_agents=3, local_dim=2, global_dim=1)\n"
        "assert cfg.top_k == 2 and coordination.method_names()[0] == 'apodt'\n"
        "assert 'torch' not in sys.modules, 'torch imported'\n"
        "try:\n"
        "    coordination.config_class('apodt')(n_agents=3, local_dim=2, global_dim=1, top_k=5)\n"
        "except ValueError as e:\n"
        "    assert 'top_k must be an int in [0, 2], got 5' in str(e), e\n"
        "else:\n"
        "    raise AssertionError('no error')\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout == "ok\n", out.stderr


def test_every_method_has_its_own_config_dataclass() -> None:
    configs = {cls.config_cls for cls in METHODS.values()}
    assert len(configs) == len(METHODS)


def test_register_your_own_method() -> None:
    @dataclass(kw_only=True)
    class MeanFieldConfig(coordination.CoordinationConfig):
        pass

    class MeanField(coordination.CoordinationModule):
        config_cls = MeanFieldConfig

        @property
        def enhanced_dim(self) -> int:
            return 2 * self.local_dim + self.global_dim

        def coordinate(self, obs):
            s, g = self.split(obs)
            mean = s.mean(dim=-2, keepdim=True).expand_as(s)
            doi = torch.full((*obs.shape[:-1], self.n_agents), 1 / self.n_agents)
            return torch.cat([s, mean, g], dim=-1), doi

    coordination.register("mean_field_test", MeanField)
    try:
        m = coordination.make("mean_field_test", n_agents=3, local_dim=2, global_dim=1)
        td = m(TensorDict({("joint", "observation"): torch.randn(4, 3, 3)}, batch_size=[4]))
        assert td["joint", "enhanced_observation"].shape == (4, 3, 5)
        with pytest.raises(ValueError, match="already registered"):
            coordination.register("mean_field_test", coordination.Full)
    finally:
        METHODS.pop("mean_field_test")


@pytest.mark.parametrize(
    ("method", "kwargs", "match"),
    [
        ("nope", {}, r"unknown coordination method 'nope'; registered: \["),
        ("podt", {"top_k": 6}, r"top_k must be an int in \[0, 5\], got 6"),
        ("podt", {"top_k": -1}, r"top_k must be an int in \[0, 5\], got -1"),
        ("apodt", {"top_k": 9}, r"top_k must be an int in \[0, 5\], got 9"),
        ("apodt", {"tau": 1.5}, r"tau must be a number in \[0, 1\]"),
        ("attention", {"key_size": 3}, r"unknown config field\(s\) \['key_size'\]"),
        ("attention", {"temperature": 0}, "temperature must be a positive number"),
        ("physical", {}, "needs adjacency"),
        ("physical", {"adjacency": torch.ones(3, 3)}, r"adjacency must have shape \(6, 6\)"),
        ("podt", {"layout": "sparse"}, "layout must be 'dense' or 'compact'"),
        ("podt", {"ema": 0.0}, "ema must be a positive number"),
    ],
)
def test_bad_config(method, kwargs, match) -> None:
    with pytest.raises(ValueError, match=match):
        coordination.make(method, n_agents=6, local_dim=2, global_dim=5, **kwargs)


@pytest.mark.parametrize("field", ["n_agents", "local_dim"])
def test_bad_sizes(field) -> None:
    sizes = {"n_agents": 6, "local_dim": 2, "global_dim": 5, field: 0}
    with pytest.raises(ValueError, match=f"{field} must be an int >= 1"):
        coordination.make("none", **sizes)


@pytest.mark.parametrize("method", ["none", "attention", "podt", "apodt"])
def test_wrong_agent_dimension_and_width(method) -> None:
    m = coordination.make(method, n_agents=6, local_dim=2, global_dim=5)
    wrong_n = TensorDict({("joint", "observation"): torch.randn(4, 5, 7)}, batch_size=[4])
    with pytest.raises(ValueError, match="expected n_agents=6 at dim -2, got 5"):
        m(wrong_n)
    wrong_w = TensorDict({("joint", "observation"): torch.randn(4, 6, 8)}, batch_size=[4])
    with pytest.raises(ValueError, match=r"expected feature width .* = 7 at dim -1, got 8"):
        m(wrong_w)


def test_podt_predictor_checks_the_action_shape() -> None:
    m = coordination.make("podt", n_agents=3, local_dim=2, global_dim=1)
    td = TensorDict(
        {
            ("joint", "observation"): torch.randn(4, 3, 3),
            ("joint", "action"): torch.randn(4, 3, 2),
            ("next", "joint", "observation"): torch.randn(4, 3, 3),
        },
        batch_size=[4],
    )
    with pytest.raises(ValueError, match=r"expected \[\*B, 3, 1\], got \(4, 3, 2\)"):
        m.predictor_loss(td)


def test_custom_group_key() -> None:
    m = coordination.make("none", n_agents=2, local_dim=1, global_dim=1, group="leg")
    td = m(TensorDict({("leg", "observation"): torch.randn(3, 2, 2)}, batch_size=[3]))
    assert ("leg", "doi") in td.keys(include_nested=True)
