"""The codebase is ruff-clean: lint rules and formatting as configured in pyproject.toml.

CI runs only the test command, so this is where a lint error or an unformatted file fails it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytest.importorskip("ruff", reason="ruff comes with the test extra")


def _ruff(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "ruff", *args, "--no-cache", str(ROOT)],
        capture_output=True, text=True, cwd=ROOT, timeout=300,
    )  # fmt: skip


@pytest.mark.integration
def test_ruff_check_passes() -> None:
    out = _ruff("check", "--output-format=concise")
    assert out.returncode == 0, out.stdout + out.stderr


@pytest.mark.integration
def test_ruff_format_leaves_every_file_as_it_is() -> None:
    out = _ruff("format", "--check")
    assert out.returncode == 0, out.stdout + out.stderr
