"""Shared test set-up: headless rendering (EGL by default) and the ``render`` marker."""

from __future__ import annotations

import functools
import os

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
