"""Each env's docstring is its spec: the generated tables in it must match the code."""

from __future__ import annotations

import importlib

import pytest

import smile_marl
from smile_marl.envs import spec_tables
from smile_marl.envs.registry import ENV_MODULES


@pytest.mark.parametrize("env_id", list(ENV_MODULES))
def test_docstring_tables_match_the_code(env_id: str) -> None:
    module = importlib.import_module(f"smile_marl.envs.{ENV_MODULES[env_id]}")
    env = smile_marl.make(env_id)
    doc = module.__doc__
    assert type(env).__doc__ == doc
    for table in (
        spec_tables.agents_table(env),
        spec_tables.observation_table(env),
        spec_tables.arguments_table(env),
    ):
        assert table in doc, f"stale table in {module.__name__}; run tools/gen_env_modules.py"
    for section in (
        "## Agents",
        "## Observations",
        "## Rewards",
        "## Episode end",
        "## Arguments",
        "## Version history",
    ):
        assert section in doc
