"""Pictures of the robot and a projection of world points onto them.

Two views share one interface, :class:`View`: ``view.frame(data) → (image, project)`` where
``image`` is ``[H, W, 3]`` uint8 and ``project(points [k, 3]) → [k, 2]`` pixel coordinates
(x right, y down), so the coordination graph is drawn the same way on either.

* :class:`GLView`: MuJoCo's own renderer (``mujoco.Renderer``), a camera tracking the robot's
  root body from the side. Headless machines need ``MUJOCO_GL=egl`` (Mesa's ``libegl1
  libegl-mesa0 libgl1-mesa-dri`` on a CPU-only machine) or ``osmesa``.
* :class:`SchematicView`: no OpenGL; a matplotlib drawing of the robot's geoms (capsules as
  segments) in the robot's plane of motion, with the floor.

:func:`make_view` picks GL when a context can be created and falls back to the schematic, saying
why.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import mujoco
import numpy as np

__all__ = ["GLView", "SchematicView", "View", "make_view", "plane_axes", "robot_size"]


def robot_size(model: mujoco.MjModel) -> float:
    """The robot's size in metres at its initial pose: the largest extent of its (non-world)
    geoms along an axis. ``model.stat.extent`` would include the floor."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    own = model.geom_bodyid != 0
    if not own.any():
        return 1.0
    lo = (data.geom_xpos[own] - model.geom_rbound[own, None]).min(axis=0)
    hi = (data.geom_xpos[own] + model.geom_rbound[own, None]).max(axis=0)
    return float(max((hi - lo).max(), 0.5))


Projector = Callable[[np.ndarray], np.ndarray]
_LONG = (int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_CYLINDER))


class View(Protocol):
    kind: str

    def frame(self, data: mujoco.MjData) -> tuple[np.ndarray, Projector]: ...

    def close(self) -> None: ...


class GLView:
    """Rendered frames from a side camera that tracks the root body.

    Args:
        model: the robot's model, for drawing only (its floor planes are enlarged).
        width, height: image size in pixels.
        distance: camera distance (default: 1.7 × :func:`robot_size`).
        elevation, azimuth: camera angles in degrees (azimuth 90: looking along +y, x to the
            right, the usual side view of the planar robots).
    """

    kind = "gl"

    def __init__(
        self,
        model: mujoco.MjModel,
        *,
        width: int = 480,
        height: int = 320,
        distance: float | None = None,
        elevation: float = -10.0,
        azimuth: float = 90.0,
    ) -> None:
        self.model = model
        self.width, self.height = int(width), int(height)
        # Offscreen buffer must hold the image; models ship 640x480 by default.
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        # A plane collides everywhere but is drawn only within its size (40 m for HalfCheetah):
        # draw the floor far enough for a whole episode.
        for g in np.flatnonzero(model.geom_type == int(mujoco.mjtGeom.mjGEOM_PLANE)):
            old = model.geom_size[g, :2].copy()
            if old.min() <= 0:  # an infinite plane is drawn as such already
                continue
            model.geom_size[g, :2] = np.maximum(old, 2000.0)
            mat = model.geom_matid[g]
            if mat >= 0 and not model.mat_texuniform[mat]:  # keep the checker's square size
                model.mat_texrepeat[mat] *= model.geom_size[g, :2] / old
        self.renderer = mujoco.Renderer(model, height=self.height, width=self.width)
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        cam.trackbodyid = 1
        cam.distance = float(distance) if distance else 1.7 * robot_size(model)
        cam.elevation, cam.azimuth = float(elevation), float(azimuth)
        self.camera = cam

    def frame(self, data: mujoco.MjData) -> tuple[np.ndarray, Projector]:
        self.renderer.update_scene(data, camera=self.camera)
        image = self.renderer.render().copy()
        return image, self._projector(self.renderer.scene.camera[0])

    def _projector(self, glcam: Any) -> Projector:
        pos = np.array(glcam.pos, dtype=np.float64)
        forward = np.array(glcam.forward, dtype=np.float64)
        up = np.array(glcam.up, dtype=np.float64)
        right = np.cross(forward, up)
        near, top, bottom = glcam.frustum_near, glcam.frustum_top, glcam.frustum_bottom
        center = glcam.frustum_center
        half_w = 0.5 * (top - bottom) * self.width / self.height  # left/right match the aspect
        W, H = self.width, self.height

        def project(points: np.ndarray) -> np.ndarray:
            d = np.asarray(points, dtype=np.float64) - pos
            z = np.maximum(d @ forward, 1e-6)
            x, y = near * (d @ right) / z, near * (d @ up) / z
            px = W * (0.5 + (x - center) / (2 * half_w))
            py = H * (top - y) / (top - bottom)
            return np.stack([px, py], axis=-1)

        return project

    def close(self) -> None:
        self.renderer.close()


def plane_axes(body_positions: np.ndarray) -> tuple[int, int]:
    """The two world axes (of x, y, z) along which the bodies spread most, relative to the root
    (body 1), over a trajectory ``[T, nbody, 3]``: x-z for the planar walkers, x-y for the
    swimmers. Returned in (horizontal, vertical) order, x first."""
    rel = body_positions[:, 1:, :] - body_positions[:, 1:2, :]
    spread = rel.reshape(-1, 3).std(axis=0) + body_positions[:, 1, :].std(axis=0)
    drop = int(np.argmin(spread))
    a, b = (i for i in range(3) if i != drop)
    return a, b


class SchematicView:
    """A matplotlib drawing of the geoms, following the root body, without OpenGL.

    Args:
        model: the robot's model.
        axes: the world axes drawn as (horizontal, vertical); see :func:`plane_axes`.
        width, height: image size in pixels.
        span: metres shown horizontally (default: 2.5 × :func:`robot_size`).
    """

    kind = "schematic"

    def __init__(
        self,
        model: mujoco.MjModel,
        *,
        axes: tuple[int, int] = (0, 2),
        width: int = 480,
        height: int = 320,
        span: float | None = None,
    ) -> None:
        import matplotlib

        matplotlib.use("Agg", force=False)
        from matplotlib.figure import Figure

        self.model = model
        self.axes = axes
        self.width, self.height = int(width), int(height)
        self.span = float(span) if span else 2.5 * robot_size(model)
        self.geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] != 0]
        dpi = 100
        self.fig = Figure(figsize=(self.width / dpi, self.height / dpi), dpi=dpi)
        self.ax = self.fig.add_axes((0, 0, 1, 1))

    def frame(self, data: mujoco.MjData) -> tuple[np.ndarray, Projector]:
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        a, b = self.axes
        xpos = data.xpos
        root = xpos[1]
        half_h = 0.5 * self.span * self.height / self.width
        cx = root[a]
        cy = root[b] if b != 2 else max(half_h * 0.8, root[b])
        ax = self.ax
        ax.clear()
        ax.set_xlim(cx - self.span / 2, cx + self.span / 2)
        ax.set_ylim(cy - half_h, cy + half_h)
        ax.set_axis_off()
        ax.set_facecolor("white")
        if b == 2:  # the floor, with ticks every metre to show motion
            ax.axhline(0.0, color="0.55", lw=2)
            for t in np.arange(np.floor(cx - self.span), cx + self.span, 1.0):
                ax.plot([t, t - 0.1], [0, -0.1], color="0.7", lw=1)
        m = self.model
        for g in self.geoms:  # capsules and cylinders as thick segments, the rest as dots
            c = data.geom_xpos[g]
            if m.geom_type[g] in _LONG:
                axis = data.geom_xmat[g].reshape(3, 3)[:, 2] * m.geom_size[g, 1]
                p0, p1 = c - axis, c + axis
                ax.plot([p0[a], p1[a]], [p0[b], p1[b]], color="0.4", lw=5, solid_capstyle="round")
            else:
                ax.scatter([c[a]], [c[b]], s=60, color="0.4")
        ax.scatter(xpos[1:, a], xpos[1:, b], s=10, color="0.15", zorder=3)
        ax.set_aspect("equal", adjustable="box")
        canvas = FigureCanvasAgg(self.fig)
        canvas.draw()
        image = np.asarray(canvas.buffer_rgba())[..., :3].copy()
        trans = ax.transData
        H = self.height

        def project(points: np.ndarray) -> np.ndarray:
            pts = np.asarray(points, dtype=np.float64)[..., [a, b]]
            disp = trans.transform(pts.reshape(-1, 2)).reshape(pts.shape)
            return np.stack([disp[..., 0], H - disp[..., 1]], axis=-1)

        return image, project

    def close(self) -> None:
        self.fig.clear()


def make_view(
    kind: str,
    model: mujoco.MjModel,
    *,
    axes: tuple[int, int] = (0, 2),
    width: int = 480,
    height: int = 320,
) -> tuple[View, str | None]:
    """``kind`` ``"auto"`` (GL, else the schematic), ``"gl"`` or ``"schematic"``.

    The GL camera looks from the side at robots moving in the x-z plane (the planar walkers) and
    from above, obliquely, at robots spread in the x-y plane (swimmers, Ant), as ``axes`` (from
    :func:`plane_axes`) says. Returns the view and, when ``"auto"`` fell back, the reason (to
    print). ``"gl"`` raises a RuntimeError naming the backend when no context can be made.
    """
    if kind not in ("auto", "gl", "schematic"):
        raise ValueError(f"renderer: expected 'auto', 'gl' or 'schematic', got {kind!r}")
    if kind != "schematic":
        try:
            elevation = -60.0 if tuple(axes) == (0, 1) else -10.0
            return GLView(model, width=width, height=height, elevation=elevation), None
        except Exception as err:  # any GL failure means: no GL here
            import os

            backend = os.environ.get("MUJOCO_GL", "<unset>")
            reason = (
                f"no OpenGL context (MUJOCO_GL={backend}: {type(err).__name__}: {err}); "
                "install Mesa's EGL (libegl1 libegl-mesa0 libgl1-mesa-dri) and set MUJOCO_GL=egl "
                "for rendered frames"
            )
            if kind == "gl":
                raise RuntimeError(reason) from err
            return SchematicView(model, axes=axes, width=width, height=height), reason
    return SchematicView(model, axes=axes, width=width, height=height), None
