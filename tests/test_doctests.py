"""The examples in module docstrings run and print what they say."""

from __future__ import annotations

import doctest
import importlib

import pytest

ENV_MODULES = ["smile_marl.envs.decomposition", "smile_marl.envs.batched"]
TORCH_MODULES = [
    "smile_marl.coordination.fixed",
    "smile_marl.coordination.attention",
    "smile_marl.coordination.apodt",
]


@pytest.mark.parametrize("name", ENV_MODULES + TORCH_MODULES)
def test_docstring_examples(name: str) -> None:
    if name in TORCH_MODULES:
        pytest.importorskip("torch")
    result = doctest.testmod(importlib.import_module(name))
    assert result.attempted > 0 and result.failed == 0
