"""Robot specifications matching Gymnasium's MuJoCo v5 envs, one class per robot.

The one module that knows each robot: its XML, frame skip, reset noise, observation segments,
reward terms, health check and info keys. Argument names and defaults are Gymnasium v5's, so
``smile_marl.make("smile/HopperJoints-v0", healthy_z_range=(0.5, inf))`` means what it means in
``gym.make("Hopper-v5", ...)``.

Rewards are computed as Gymnasium computes them, ``(forward + survive) - (ctrl + contact)``, term
by term and in the same floating-point order, so the two agree bit for bit.

Every hook reads MuJoCo fields from ``f``: an ``MjData`` (one robot, the PettingZoo env) or a
namespace of the same fields stacked with a leading batch dimension (``N`` robots, the batched
engine), so both APIs run the same code. Indexing is ``[..., k]`` and reductions are over the
trailing axes for that reason.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import mujoco
import numpy as np

from smile_marl.envs.decomposition import (
    BodySegment,
    DofSegment,
    QposSegment,
    QvelSegment,
    Segment,
    compile_xml_path,
    gymnasium_asset,
)

__all__ = [
    "ROBOTS",
    "Ant",
    "HalfCheetah",
    "Hopper",
    "Humanoid",
    "ManySegmentSwimmer",
    "Robot",
    "Swimmer",
    "Walker2d",
    "many_segment_swimmer_xml",
]

_INF = float("inf")
_add_reduce = np.add.reduce


def _at(x: np.ndarray, k: int) -> Any:
    """``x[..., k]`` as a copy: a scalar for one robot (``x[k]``), a new array for a batch.

    (``x[..., k]`` of a 1-D array is a 0-d *view*, which would change as the simulation runs.)
    """
    return x[k] if x.ndim == 1 else x[..., k].copy()


def _xy_info(f: Any) -> dict[str, Any]:
    """Gymnasium's position info for robots that move in the plane (Swimmer, Ant)."""
    return {
        "x_position": _at(f.qpos, 0),
        "y_position": _at(f.qpos, 1),
        "distance_from_origin": _norm(f.qpos[..., 0:2]),
    }


def _norm(xy: np.ndarray) -> Any:
    """Gymnasium's ``np.linalg.norm(qpos[0:2], ord=2)``, row by row for a batch."""
    return np.linalg.norm(xy, ord=2) if xy.ndim == 1 else np.linalg.norm(xy, ord=2, axis=-1)


def _sum_last2(x: np.ndarray) -> Any:
    """``np.sum`` over a ``[nbody, 6]`` field (one robot) or each robot's (a batch)."""
    return np.sum(x) if x.ndim == 2 else np.sum(x.reshape(*x.shape[:-2], -1), axis=-1)


class Robot:
    """Base robot spec. Subclasses set the class attributes and override the hooks.

    Args:
        **params: overrides of :attr:`defaults` (Gymnasium v5 argument names).

    Raises:
        ValueError: an unknown parameter name, or a parameter of the wrong kind.
    """

    name: ClassVar[str]
    gymnasium_id: ClassVar[str | None] = None
    defaults: ClassVar[dict[str, Any]]
    qvel_noise: ClassVar[str] = "uniform"  # "uniform" or "normal", as in Gymnasium's reset_model
    position_dims: ClassVar[int] = 1  # 1: progress along x; 2: along x and y
    needs_rne_post_constraint: ClassVar[bool] = False  # obs or reward read cfrc_ext
    camera_module: ClassVar[str | None] = None  # Gymnasium module holding DEFAULT_CAMERA_CONFIG
    batch_fields: ClassVar[tuple[str, ...]] = ()  # derived MjData fields the hooks read

    def __init__(self, **params: Any) -> None:
        unknown = sorted(set(params) - set(self.defaults))
        if unknown:
            raise ValueError(
                f"unknown argument(s) {unknown} for {self.name}; accepted: {sorted(self.defaults)}"
            )
        self.params: dict[str, Any] = {**self.defaults, **params}
        p = self.params
        self._forward_reward_weight = p["forward_reward_weight"]
        self._ctrl_cost_weight = p["ctrl_cost_weight"]
        for key in ("frame_skip",):
            if not isinstance(p[key], (int, np.integer)) or p[key] < 1:
                raise ValueError(f"{key} must be a positive int, got {p[key]!r}")
        for key, value in p.items():
            if key.endswith("_weight") or key in ("reset_noise_scale", "healthy_reward"):
                if not isinstance(
                    value, (int, float, np.floating, np.integer)
                ) or not math.isfinite(value):
                    raise ValueError(f"{key} must be a finite number, got {value!r}")
            if key.endswith("_range") and (
                not isinstance(value, (tuple, list)) or len(value) != 2 or value[0] > value[1]
            ):
                raise ValueError(
                    f"{key} must be a (low, high) pair with low <= high, got {value!r}"
                )

    # -- model ---------------------------------------------------------------------------------
    def load_model(self) -> mujoco.MjModel:
        return compile_xml_path(gymnasium_asset(self.params["xml_file"]))

    @property
    def frame_skip(self) -> int:
        return int(self.params["frame_skip"])

    def camera_config(self) -> dict[str, Any] | None:
        if self.camera_module is None:
            return None
        import importlib

        return dict(importlib.import_module(self.camera_module).DEFAULT_CAMERA_CONFIG)

    # -- hooks -----------------------------------------------------------------------------------
    def segments(self, model: mujoco.MjModel) -> list[Segment]:
        """The single-robot observation (Gymnasium's ``_get_obs``) as segments."""
        skip = (
            self.position_dims if self.params["exclude_current_positions_from_observation"] else 0
        )
        return [QposSegment(skip=skip), QvelSegment()]

    def position(self, model: mujoco.MjModel, f: Any) -> Any:
        """The position whose change rewards progress: x (``position_dims == 1``) or (x, y), as a
        copy; ``[...]`` or ``[..., 2]``."""
        return _at(f.qpos, 0) if self.position_dims == 1 else f.qpos[..., :2].copy()

    def healthy(self, f: Any) -> Any:
        return True

    def terminates(self, f: Any) -> Any:
        return False

    def ctrl_cost(self, action: np.ndarray, f: Any) -> Any:
        # np.add.reduce is np.sum's reduction: bitwise equal to Gymnasium's np.sum(np.square(a)).
        return self._ctrl_cost_weight * _add_reduce(np.square(action), -1)

    def contact_cost(self, f: Any) -> Any:
        return None

    def survive_reward(self, f: Any) -> Any:
        return None

    def position_info(self, model: mujoco.MjModel, f: Any) -> dict[str, Any]:
        return {"x_position": _at(f.qpos, 0)}

    # -- shared ----------------------------------------------------------------------------------
    def zero_velocity(self, batch: tuple[int, ...] = ()) -> Any:
        if self.position_dims == 1:
            return np.zeros(batch) if batch else 0.0
        return np.zeros((*batch, 2))

    def reward(self, velocity: Any, action: np.ndarray, f: Any) -> tuple[Any, dict[str, Any]]:
        """``(reward, terms)`` exactly as Gymnasium's ``_get_rew``; terms sum to the reward."""
        forward = self._forward_reward_weight * (
            velocity if self.position_dims == 1 else velocity[..., 0]
        )
        survive = self.survive_reward(f)
        ctrl = self.ctrl_cost(action, f)
        contact = self.contact_cost(f)
        rewards = forward if survive is None else forward + survive
        costs = ctrl if contact is None else ctrl + contact
        terms = {"reward_forward": forward, "reward_ctrl": -ctrl}
        if contact is not None:
            terms["reward_contact"] = -contact
        if survive is not None:
            terms["reward_survive"] = survive
        return rewards - costs, terms

    def info(self, model: mujoco.MjModel, f: Any, velocity: Any) -> dict:
        """Gymnasium's step info without the reward terms: positions, then velocities."""
        info = self.position_info(model, f)
        if self.position_dims == 1:
            info["x_velocity"] = velocity
        else:
            info["x_velocity"] = _at(velocity, 0)
            info["y_velocity"] = _at(velocity, 1)
        return info

    def reward_term_names(self) -> tuple[str, ...]:
        names = ["reward_forward", "reward_ctrl"]
        if type(self).contact_cost is not Robot.contact_cost:
            names.append("reward_contact")
        if type(self).survive_reward is not Robot.survive_reward:
            names.append("reward_survive")
        return tuple(names)

    def reset_noise(
        self, rng: np.random.Generator, init_qpos: np.ndarray, init_qvel: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Initial ``(qpos, qvel)``, drawing from ``rng`` in Gymnasium's order."""
        s = self.params["reset_noise_scale"]
        qpos = init_qpos + rng.uniform(low=-s, high=s, size=init_qpos.size)
        if self.qvel_noise == "normal":
            qvel = init_qvel + s * rng.standard_normal(init_qvel.size)
        else:
            qvel = init_qvel + rng.uniform(low=-s, high=s, size=init_qvel.size)
        return qpos, qvel


class _Planar(Robot):
    """Hopper and Walker2d: x progress, survive reward, health from z and pitch, qvel clipped."""

    def segments(self, model: mujoco.MjModel) -> list[Segment]:
        skip = 1 if self.params["exclude_current_positions_from_observation"] else 0
        return [QposSegment(skip=skip), QvelSegment(clip=10.0)]

    def survive_reward(self, f: Any) -> Any:
        return self.healthy(f) * self.params["healthy_reward"]

    def terminates(self, f: Any) -> Any:
        return ~self.healthy(f) & bool(self.params["terminate_when_unhealthy"])

    def position_info(self, model: mujoco.MjModel, f: Any) -> dict[str, Any]:
        return {
            "x_position": _at(f.qpos, 0),
            "z_distance_from_origin": _at(f.qpos, 1) - model.qpos0[1],
        }


class HalfCheetah(Robot):
    name = "HalfCheetah"
    gymnasium_id = "HalfCheetah-v5"
    qvel_noise = "normal"
    camera_module = "gymnasium.envs.mujoco.half_cheetah_v5"
    defaults: ClassVar[dict[str, Any]] = {
        "xml_file": "half_cheetah.xml",
        "frame_skip": 5,
        "forward_reward_weight": 1.0,
        "ctrl_cost_weight": 0.1,
        "reset_noise_scale": 0.1,
        "exclude_current_positions_from_observation": True,
    }


class Hopper(_Planar):
    name = "Hopper"
    gymnasium_id = "Hopper-v5"
    camera_module = "gymnasium.envs.mujoco.hopper_v5"
    defaults: ClassVar[dict[str, Any]] = {
        "xml_file": "hopper.xml",
        "frame_skip": 4,
        "forward_reward_weight": 1.0,
        "ctrl_cost_weight": 1e-3,
        "healthy_reward": 1.0,
        "terminate_when_unhealthy": True,
        "healthy_state_range": (-100.0, 100.0),
        "healthy_z_range": (0.7, _INF),
        "healthy_angle_range": (-0.2, 0.2),
        "reset_noise_scale": 5e-3,
        "exclude_current_positions_from_observation": True,
    }

    def healthy(self, f: Any) -> Any:
        p = self.params
        z, angle = f.qpos[..., 1], f.qpos[..., 2]
        state = np.concatenate([f.qpos, f.qvel], axis=-1)[..., 2:]
        lo, hi = p["healthy_state_range"]
        healthy_state = np.all((lo < state) & (state < hi), axis=-1)
        healthy_z = (p["healthy_z_range"][0] < z) & (z < p["healthy_z_range"][1])
        healthy_angle = (p["healthy_angle_range"][0] < angle) & (
            angle < p["healthy_angle_range"][1]
        )
        return healthy_state & healthy_z & healthy_angle


class Walker2d(_Planar):
    name = "Walker2d"
    gymnasium_id = "Walker2d-v5"
    camera_module = "gymnasium.envs.mujoco.walker2d_v5"
    defaults: ClassVar[dict[str, Any]] = {
        "xml_file": "walker2d_v5.xml",
        "frame_skip": 4,
        "forward_reward_weight": 1.0,
        "ctrl_cost_weight": 1e-3,
        "healthy_reward": 1.0,
        "terminate_when_unhealthy": True,
        "healthy_z_range": (0.8, 2.0),
        "healthy_angle_range": (-1.0, 1.0),
        "reset_noise_scale": 5e-3,
        "exclude_current_positions_from_observation": True,
    }

    def healthy(self, f: Any) -> Any:
        p = self.params
        z, angle = f.qpos[..., 1], f.qpos[..., 2]
        healthy_z = (p["healthy_z_range"][0] < z) & (z < p["healthy_z_range"][1])
        healthy_angle = (p["healthy_angle_range"][0] < angle) & (
            angle < p["healthy_angle_range"][1]
        )
        return healthy_z & healthy_angle


class Swimmer(Robot):
    name = "Swimmer"
    gymnasium_id = "Swimmer-v5"
    position_dims = 2
    defaults: ClassVar[dict[str, Any]] = {
        "xml_file": "swimmer.xml",
        "frame_skip": 4,
        "forward_reward_weight": 1.0,
        "ctrl_cost_weight": 1e-4,
        "reset_noise_scale": 0.1,
        "exclude_current_positions_from_observation": True,
    }

    def position_info(self, model: mujoco.MjModel, f: Any) -> dict[str, Any]:
        return _xy_info(f)


def many_segment_swimmer_xml(
    n_segments: int, *, segment_length: float = 1.0, gear: float = 150.0
) -> str:
    """MJCF of a planar swimmer with ``n_segments`` capsules and ``n_segments - 1`` motors.

    ``n_segments=3`` reproduces Gymnasium's ``swimmer.xml`` physics (same densities, viscosity,
    integrator, armature and gear).
    """
    if not isinstance(n_segments, (int, np.integer)) or n_segments < 2:
        raise ValueError(f"n_segments must be an int >= 2, got {n_segments!r}")
    L = float(segment_length)
    bodies = ""
    for k in range(n_segments - 1, 0, -1):
        bodies = (
            f'<body name="seg{k}" pos="{-L if k > 1 else 0.5} 0 0">'
            f'<geom density="1000" fromto="0 0 0 {-L} 0 0" size="0.1" type="capsule"/>'
            f'<joint axis="0 0 1" limited="true" name="motor{k}_rot" pos="0 0 0" '
            f'range="-100 100" type="hinge"/>{bodies}</body>'
        )
    motors = "".join(
        f'<motor ctrllimited="true" ctrlrange="-1 1" gear="{gear}" joint="motor{k}_rot"/>'
        for k in range(1, n_segments)
    )
    return f"""<mujoco model="swimmer{n_segments}">
  <compiler angle="degree" coordinate="local" inertiafromgeom="true"/>
  <option density="4000" integrator="RK4" timestep="0.01" viscosity="0.1"/>
  <default><geom conaffinity="0" condim="1" contype="0" rgba="0.8 0.6 .4 1"/>
    <joint armature="0.1"/></default>
  <asset>
    <texture builtin="gradient" height="100" rgb1="1 1 1" rgb2="0 0 0" type="skybox" width="100"/>
    <texture builtin="checker" height="100" name="texplane" rgb1="0 0 0" rgb2="0.8 0.8 0.8"
      type="2d" width="100"/>
    <material name="MatPlane" reflectance="0.5" shininess="1" specular="1" texrepeat="30 30"
      texture="texplane"/>
  </asset>
  <worldbody>
    <light cutoff="100" diffuse="1 1 1" dir="-0 0 -1.3" directional="true" exponent="1"
      pos="0 0 1.3" specular=".1 .1 .1"/>
    <geom condim="3" material="MatPlane" name="floor" pos="0 0 -0.1" rgba="0.8 0.9 0.8 1"
      size="{40 + 2 * n_segments} {40 + 2 * n_segments} 0.1" type="plane"/>
    <body name="torso" pos="0 0 0">
      <camera name="track" mode="trackcom" pos="0 {-1.5 * n_segments} {1.5 * n_segments}"
        xyaxes="1 0 0 0 1 1"/>
      <geom density="1000" fromto="1.5 0 0 0.5 0 0" size="0.1" type="capsule"/>
      <joint axis="1 0 0" name="slider1" pos="0 0 0" type="slide"/>
      <joint axis="0 1 0" name="slider2" pos="0 0 0" type="slide"/>
      <joint axis="0 0 1" name="free_body_rot" pos="0 0 0" type="hinge"/>
      {bodies}
    </body>
  </worldbody>
  <actuator>{motors}</actuator>
</mujoco>"""


class ManySegmentSwimmer(Swimmer):
    """Swimmer-v5's dynamics and reward on a generated chain of ``n_segments`` capsules."""

    name = "ManySegmentSwimmer"
    gymnasium_id = None
    defaults: ClassVar[dict[str, Any]] = {**Swimmer.defaults, "n_segments": 10}
    del defaults["xml_file"]

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        many_segment_swimmer_xml(self.params["n_segments"])  # validates n_segments

    def load_model(self) -> mujoco.MjModel:
        return mujoco.MjModel.from_xml_string(many_segment_swimmer_xml(self.params["n_segments"]))


class Ant(Robot):
    name = "Ant"
    gymnasium_id = "Ant-v5"
    qvel_noise = "normal"
    position_dims = 2
    needs_rne_post_constraint = True
    camera_module = "gymnasium.envs.mujoco.ant_v5"
    batch_fields = ("xpos",)
    defaults: ClassVar[dict[str, Any]] = {
        "xml_file": "ant.xml",
        "frame_skip": 5,
        "forward_reward_weight": 1.0,
        "ctrl_cost_weight": 0.5,
        "contact_cost_weight": 5e-4,
        "healthy_reward": 1.0,
        "main_body": 1,
        "terminate_when_unhealthy": True,
        "healthy_z_range": (0.2, 1.0),
        "contact_force_range": (-1.0, 1.0),
        "reset_noise_scale": 0.1,
        "exclude_current_positions_from_observation": True,
        "include_cfrc_ext_in_observation": True,
    }

    def segments(self, model: mujoco.MjModel) -> list[Segment]:
        segs = super().segments(model)
        if self.params["include_cfrc_ext_in_observation"]:
            segs.append(
                BodySegment("cfrc_ext", start=1, clip=tuple(self.params["contact_force_range"]))
            )
        return segs

    def main_body_id(self, model: mujoco.MjModel) -> int:
        body = self.params["main_body"]
        if isinstance(body, str):
            idx = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
            if idx < 0:
                raise ValueError(f"main_body {body!r} is not a body of the model")
            return idx
        if not 0 <= int(body) < model.nbody:
            raise ValueError(f"main_body {body!r} is not a body index in [0, {model.nbody})")
        return int(body)

    def position(self, model: mujoco.MjModel, f: Any) -> np.ndarray:
        return f.xpos[..., self.main_body_id(model), :2].copy()

    def healthy(self, f: Any) -> Any:
        state = np.concatenate([f.qpos, f.qvel], axis=-1)
        lo, hi = self.params["healthy_z_range"]
        return np.isfinite(state).all(axis=-1) & (lo <= state[..., 2]) & (state[..., 2] <= hi)

    def survive_reward(self, f: Any) -> Any:
        return self.healthy(f) * self.params["healthy_reward"]

    def terminates(self, f: Any) -> Any:
        return ~self.healthy(f) & bool(self.params["terminate_when_unhealthy"])

    def contact_cost(self, f: Any) -> Any:
        lo, hi = self.params["contact_force_range"]
        forces = np.clip(f.cfrc_ext, lo, hi)
        return self.params["contact_cost_weight"] * _sum_last2(np.square(forces))

    def position_info(self, model: mujoco.MjModel, f: Any) -> dict[str, Any]:
        return _xy_info(f)


class Humanoid(Robot):
    name = "Humanoid"
    gymnasium_id = "Humanoid-v5"
    position_dims = 2
    needs_rne_post_constraint = True
    camera_module = "gymnasium.envs.mujoco.humanoid_v5"
    batch_fields = ("xipos", "ten_length", "ten_velocity")
    defaults: ClassVar[dict[str, Any]] = {
        "xml_file": "humanoid.xml",
        "frame_skip": 5,
        "forward_reward_weight": 1.25,
        "ctrl_cost_weight": 0.1,
        "contact_cost_weight": 5e-7,
        "contact_cost_range": (-_INF, 10.0),
        "healthy_reward": 5.0,
        "terminate_when_unhealthy": True,
        "healthy_z_range": (1.0, 2.0),
        "reset_noise_scale": 1e-2,
        "exclude_current_positions_from_observation": True,
        "include_cinert_in_observation": True,
        "include_cvel_in_observation": True,
        "include_qfrc_actuator_in_observation": True,
        "include_cfrc_ext_in_observation": True,
    }

    def segments(self, model: mujoco.MjModel) -> list[Segment]:
        p = self.params
        segs = super().segments(model)
        if p["include_cinert_in_observation"]:
            segs.append(BodySegment("cinert", start=1))
        if p["include_cvel_in_observation"]:
            segs.append(BodySegment("cvel", start=1))
        if p["include_qfrc_actuator_in_observation"]:
            segs.append(DofSegment("qfrc_actuator", start=6))
        if p["include_cfrc_ext_in_observation"]:
            segs.append(BodySegment("cfrc_ext", start=1))
        return segs

    def position(self, model: mujoco.MjModel, f: Any) -> np.ndarray:
        mass = np.expand_dims(model.body_mass, axis=1)
        return (np.sum(mass * f.xipos, axis=-2) / np.sum(mass))[..., 0:2].copy()

    def healthy(self, f: Any) -> Any:
        lo, hi = self.params["healthy_z_range"]
        return (lo < f.qpos[..., 2]) & (f.qpos[..., 2] < hi)

    def survive_reward(self, f: Any) -> Any:
        return self.healthy(f) * self.params["healthy_reward"]

    def terminates(self, f: Any) -> Any:
        return ~self.healthy(f) & bool(self.params["terminate_when_unhealthy"])

    def ctrl_cost(self, action: np.ndarray, f: Any) -> Any:
        return self.params["ctrl_cost_weight"] * np.sum(np.square(f.ctrl), axis=-1)

    def contact_cost(self, f: Any) -> Any:
        cost = self.params["contact_cost_weight"] * _sum_last2(np.square(f.cfrc_ext))
        lo, hi = self.params["contact_cost_range"]
        return np.clip(cost, lo, hi)

    def position_info(self, model: mujoco.MjModel, f: Any) -> dict[str, Any]:
        return {
            "x_position": _at(f.qpos, 0),
            "y_position": _at(f.qpos, 1),
            "tendon_length": f.ten_length.copy(),
            "tendon_velocity": f.ten_velocity.copy(),
            "distance_from_origin": _norm(f.qpos[..., 0:2]),
        }


ROBOTS: dict[str, type[Robot]] = {
    cls.name: cls
    for cls in (Swimmer, Hopper, Walker2d, HalfCheetah, Ant, Humanoid, ManySegmentSwimmer)
}
