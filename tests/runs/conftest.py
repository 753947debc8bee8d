"""Tiny training configs (:mod:`tests.tiny`)."""

from __future__ import annotations

import pytest

pytest.importorskip("torchrl")
pytest.importorskip("hydra")

from tests.tiny import tiny_cfg  # noqa: F401  (the fixture)
