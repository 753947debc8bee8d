"""Shared test set-up: headless rendering (EGL by default), the ``render`` marker, and the two
tiers: a test that starts a smile_marl process (a trainer, a CLI, a grid) is marked
``integration``; the fast tier (``-m "not integration"``) fails one that forgets it."""

from __future__ import annotations

import functools
import os
import subprocess
from pathlib import Path

import pytest

# Headless rendering on a CPU-only machine (Debian's Mesa EGL); a display-less GLFW fails.
os.environ.setdefault("MUJOCO_GL", "egl")


@functools.cache
def _gl_error() -> str | None:
    try:
        import mujoco

        ctx = mujoco.GLContext(8, 8)
        ctx.make_current()
        ctx.free()
    except Exception as err:  # noqa: BLE001 - any failure means no usable backend
        return f"{type(err).__name__}: {err}"
    return None


def pytest_runtest_setup(item: pytest.Item) -> None:
    if item.get_closest_marker("render") is not None and _gl_error() is not None:
        pytest.skip(
            f"no OpenGL backend for MUJOCO_GL={os.environ['MUJOCO_GL']} ({_gl_error()}); install "
            "Debian's libegl1 libegl-mesa0 libgl1-mesa-dri (.ci/run does)"
        )


def _ours(args: object) -> bool:
    """``args`` of a ``subprocess`` call start one of smile_marl's processes (a console script,
    ``python -m smile_marl…`` or code that imports it); a library's own helper process (glfw's
    version probe, git) is not one."""
    if isinstance(args, (str, bytes, os.PathLike)):
        words = os.fsdecode(args).split()
    else:
        words = [os.fsdecode(a) for a in args]  # type: ignore[attr-defined]
    return bool(words) and (
        Path(words[0]).name.startswith("smile-") or any("smile_marl" in w for w in words[1:])
    )


@pytest.fixture(autouse=True)
def _fast_tier_starts_no_python(request: pytest.FixtureRequest, monkeypatch) -> None:
    if request.node.get_closest_marker("integration") is not None:
        return
    real = subprocess.Popen.__init__

    def guarded(self, args, *a, **kw):
        if _ours(args):
            raise AssertionError(
                f"{request.node.nodeid} starts a smile_marl process ({args!r}): mark it "
                "@pytest.mark.integration (the fast tier runs in this process only)"
            )
        return real(self, args, *a, **kw)

    monkeypatch.setattr(subprocess.Popen, "__init__", guarded)


@pytest.fixture(scope="session")
def finished_run(tmp_path_factory):
    """``finished_run(*overrides)`` → the run dir of a finished tiny run (:data:`tests.tiny.TINY`
    and ``overrides``), trained in this process once per session for each distinct set of
    overrides and shared by every test that asks for it: copy it before changing anything."""
    pytest.importorskip("torchrl")
    from hydra import compose, initialize_config_dir

    from smile_marl.algos import train
    from tests.tiny import TINY

    cache: dict[tuple[str, ...], Path] = {}

    def make(*overrides: str) -> Path:
        if overrides not in cache:
            run_dir = tmp_path_factory.mktemp("finished") / "run"
            with initialize_config_dir(config_dir=str(train.CONFIG_DIR), version_base=None):
                cfg = compose("config", overrides=[*TINY, *overrides, f"run_dir={run_dir}"])
            train.run(cfg)
            cache[overrides] = run_dir
        return cache[overrides]

    return make
