"""Your own robot: the robot spec of ``smile/CustomJoints-v0``, for any MJCF file whose robot has
a free or planar root.

The root is the first body under the world that has joints; its joints come first in ``qpos``
and no actuator drives them (they form the global state). Two kinds are understood:

* **free**: one free joint. Progress is the root's (x, y), forward reward on x; height is
  ``qpos[2]``; the observation skips x and y (as Ant's).
* **planar**: slide and hinge joints in any order, with a slide along x (``rootx``), optionally
  one along y (progress in x and y, as Swimmer's) and one along z (the height): Gymnasium's
  x, z, y order and dm_control's z, x, y alike. The observation skips the x (and y) slides (as
  Hopper's, HalfCheetah's, Swimmer's).

Any other root (a fixed base, a ball joint, no slide along x) is refused with a ValueError
naming the body and its joints. Every actuator must drive one hinge or slide joint
(:class:`~smile_marl.envs.decomposition.Decomposition`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, ClassVar

import mujoco
import numpy as np

from smile_marl.envs.decomposition import QposSegment, QvelSegment, Segment
from smile_marl.envs.robots import Robot

__all__ = ["DEFAULT_XML", "CustomRobot", "root_of"]

#: the MJCF file ``smile/CustomJoints-v0`` loads when no ``xml_file`` is given: a planar
#: four-joint crawler written for the docs.
DEFAULT_XML = Path(__file__).resolve().parent / "assets" / "crawler.xml"

_FREE, _SLIDE, _HINGE = (
    int(mujoco.mjtJoint.mjJNT_FREE),
    int(mujoco.mjtJoint.mjJNT_SLIDE),
    int(mujoco.mjtJoint.mjJNT_HINGE),
)


def _axis_is(model: mujoco.MjModel, j: int, k: int) -> bool:
    axis = np.asarray(model.jnt_axis[j], dtype=np.float64)
    unit = np.zeros(3)
    unit[k] = 1.0
    return bool(np.allclose(axis / max(np.linalg.norm(axis), 1e-12), unit, atol=1e-6))


def root_of(model: mujoco.MjModel, where: str = "model") -> dict[str, Any]:
    """The root of ``model``: ``{"body", "kind" ("free" | "planar"), "position_dims" (1 or 2),
    "x", "z" (qpos indices; z None when the root has no height coordinate), "nq" (its qpos
    entries)}``; a ValueError naming what is unsupported otherwise."""
    bodies = [b for b in range(1, model.nbody) if model.body_parentid[b] == 0]
    rooted = [b for b in bodies if model.body_jntnum[b] > 0]
    if not rooted:
        names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in bodies]
        raise ValueError(
            f"{where}: no body under the world has a joint (bodies {names}): a fixed-base robot "
            "has no root to move; smile/CustomJoints-v0 needs a free or planar root"
        )
    body = rooted[0]
    bname = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body)
    first = int(model.body_jntadr[body])
    joints = list(range(first, first + int(model.body_jntnum[body])))
    jnames = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in joints]
    types = [int(model.jnt_type[j]) for j in joints]
    if model.jnt_qposadr[first] != 0:
        raise ValueError(f"{where}: the root body {bname!r}'s joints must come first in qpos")
    actuated = {
        int(model.actuator_trnid[a, 0])
        for a in range(model.nu)
        if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
    }
    driven = [n for j, n in zip(joints, jnames) if j in actuated]
    if driven:
        raise ValueError(
            f"{where}: the root body {bname!r}'s joints {driven} are driven by actuators; the "
            "root's joints are the global state (move the actuated joints to a child body)"
        )
    if types[0] == _FREE:
        if len(joints) != 1:
            raise ValueError(f"{where}: the root body {bname!r} has a free joint and more {jnames}")
        return {"body": bname, "kind": "free", "position_dims": 2, "x": 0, "y": 1, "z": 2,
                "nq": 7}  # fmt: skip
    if any(t not in (_SLIDE, _HINGE) for t in types):
        kinds = [mujoco.mjtJoint(t).name for t in types]
        raise ValueError(
            f"{where}: the root body {bname!r} has joints {jnames} ({kinds}); expected a free "
            "joint or planar slide/hinge joints with a slide along x"
        )

    def slide(k: int) -> int | None:  # the qpos index of the root's slide along axis k
        found = [j for j, t in zip(joints, types) if t == _SLIDE and _axis_is(model, j, k)]
        return int(model.jnt_qposadr[found[0]]) if found else None

    x, y, z = slide(0), slide(1), slide(2)
    if x is None:
        axes = {n: model.jnt_axis[j].tolist() for j, n, t in zip(joints, jnames, types)
                if t == _SLIDE}  # fmt: skip
        raise ValueError(
            f"{where}: the root body {bname!r} has no slide along x (its slides: {axes}); "
            "progress is measured along x (1 0 0)"
        )
    return {"body": bname, "kind": "planar", "position_dims": 1 if y is None else 2, "x": x,
            "y": y, "z": z, "nq": len(joints)}  # fmt: skip


class CustomRobot(Robot):
    """The robot of an MJCF file of yours (``xml_file``), Gymnasium-style reward and reset.

    ``reward = forward_reward_weight · ẋ_root − ctrl_cost_weight · ‖a‖² (+ healthy_reward where
    healthy_z_range is given and the root's height lies in it)``; the episode terminates when the
    height leaves ``healthy_z_range`` (with ``terminate_when_unhealthy``); reset adds uniform
    noise of ``reset_noise_scale`` to ``qpos`` and ``qvel``.
    """

    name = "Custom"
    gymnasium_id = None
    defaults: ClassVar[dict[str, Any]] = {
        "xml_file": None,
        "ignore_actuators": (),
        "frame_skip": 5,
        "forward_reward_weight": 1.0,
        "ctrl_cost_weight": 0.1,
        "healthy_reward": 1.0,
        "healthy_z_range": None,
        "terminate_when_unhealthy": True,
        "reset_noise_scale": 0.1,
        "exclude_current_positions_from_observation": True,
    }

    def __init__(self, **params: Any) -> None:
        z_range = params.get("healthy_z_range")
        # the base class checks ranges as (low, high) pairs; None (no health check) is ours
        super().__init__(
            **{**params, "healthy_z_range": (0.0, 0.0) if z_range is None else z_range}
        )
        if z_range is not None:
            lo, hi = (float(v) for v in z_range)
            if math.isnan(lo) or math.isnan(hi):
                raise ValueError(f"healthy_z_range must be a (low, high) pair, got {z_range!r}")
            z_range = (lo, hi)
        self.params["healthy_z_range"] = z_range
        xml = self.params["xml_file"]
        if xml is None:
            xml = DEFAULT_XML
        if not isinstance(xml, (str, Path)):
            raise ValueError(f"xml_file must be the path of an MJCF file, got {xml!r}")
        path = Path(xml).expanduser()
        if not path.is_file():
            raise ValueError(f"xml_file {str(xml)!r}: no such file")
        self.xml_path = path.resolve()
        self.params["xml_file"] = str(self.xml_path)
        self.root: dict[str, Any] | None = None

    def load_model(self) -> mujoco.MjModel:
        where = f"xml_file {str(self.xml_path)!r}"
        try:
            model = mujoco.MjModel.from_xml_path(str(self.xml_path))
        except ValueError as err:  # MuJoCo's parse and compile errors
            first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
            raise ValueError(f"{where}: MuJoCo could not load it ({first})") from None
        self.root = root_of(model, where)
        self.position_dims = self.root["position_dims"]  # type: ignore[misc]
        if self.params["healthy_z_range"] is not None and self.root["z"] is None:
            raise ValueError(
                f"healthy_z_range: the root body {self.root['body']!r} of {where} has no "
                "height coordinate (no free joint, no slide joint along z)"
            )
        return model

    # -- hooks -----------------------------------------------------------------------------------
    def healthy(self, f: Any) -> Any:
        z_range = self.params["healthy_z_range"]
        if z_range is None:
            return True
        z = f.qpos[..., self.root["z"]]
        return (z_range[0] < z) & (z < z_range[1])

    def survive_reward(self, f: Any) -> Any:
        if self.params["healthy_z_range"] is None:
            return None
        return self.healthy(f) * self.params["healthy_reward"]

    def terminates(self, f: Any) -> Any:
        if self.params["healthy_z_range"] is None or not self.params["terminate_when_unhealthy"]:
            return False
        return ~self.healthy(f)

    def _xy(self) -> tuple[int, int | None]:
        assert self.root is not None
        return self.root["x"], self.root["y"]

    def segments(self, model: mujoco.MjModel) -> list[Segment]:
        x, y = self._xy()
        leading = (x, y) == (0, 1) if self.position_dims == 2 else x == 0
        if leading or not self.params["exclude_current_positions_from_observation"]:
            return super().segments(model)
        return [QposSegment(exclude=(x,) if y is None else (x, y)), QvelSegment()]

    def position(self, model: mujoco.MjModel, f: Any) -> Any:
        x, y = self._xy()
        if y is None:
            return f.qpos[x] if f.qpos.ndim == 1 else f.qpos[..., x].copy()
        return f.qpos[..., [x, y]]

    def position_info(self, model: mujoco.MjModel, f: Any) -> dict[str, Any]:
        x, y = self._xy()
        info = {"x_position": f.qpos[x] if f.qpos.ndim == 1 else f.qpos[..., x].copy()}
        if y is not None:
            info["y_position"] = f.qpos[y] if f.qpos.ndim == 1 else f.qpos[..., y].copy()
        return info

    def reward_term_names(self) -> tuple[str, ...]:
        names = ("reward_forward", "reward_ctrl")
        return (*names, "reward_survive") if self.params["healthy_z_range"] is not None else names
