"""The PettingZoo ParallelEnv over a robot: one agent per actuated joint.

:class:`JointsEnv` holds the invariants shared by every robot (validation, seeding, truncation,
instability handling, rendering); the robot-specific physics comes from a
:class:`~smile_marl.envs.robots.Robot` spec. Each registered robot is a thin subclass in its own
versioned module (``half_cheetah_joints_v0.py`` …) whose docstring is its specification.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium
import mujoco
import numpy as np
from gymnasium.utils import EzPickle, seeding
from pettingzoo import ParallelEnv

from smile_marl.envs.decomposition import Decomposition, ObservationLayout
from smile_marl.envs.partitions import AgentPartition, resolve_partition
from smile_marl.envs.robots import Robot

__all__ = ["JointsEnv"]

_BADQPOS = int(mujoco.mjtWarning.mjWARN_BADQPOS)
_BADQVEL = int(mujoco.mjtWarning.mjWARN_BADQVEL)
_BADQACC = int(mujoco.mjtWarning.mjWARN_BADQACC)

_RENDER_MODES = ("rgb_array", "depth_array")


class JointsEnv(ParallelEnv, EzPickle):
    """One agent per actuated joint of a MuJoCo robot (base class; use a registered robot).

    Keyword Args:
        max_cycles: steps after which every agent is truncated (Gymnasium's TimeLimit: 1000).
        render_mode: ``None``, ``"rgb_array"`` or ``"depth_array"`` (headless: set
            ``MUJOCO_GL=egl``), or ``"human"`` where a display exists.
        width, height, camera_id, camera_name, max_geom, visual_options: rendering, as in
            Gymnasium's ``MujocoEnv``.
        state_dtype: ``"float64"`` (default: :meth:`state` is Gymnasium's observation, bit for
            bit) or ``"float32"`` (the state a centralised critic in TorchRL or BenchMARL takes
            as it is; ``state_space`` follows).
        obs_k: the observation depth (MaMuJoCo's ``agent_obsk``; default 0): agent ``i``'s
            ``s_i`` also holds the local states of the agents within ``obs_k`` hops in
            ``decomposition.adjacency``, zero-padded to equal widths
            (:class:`~smile_marl.envs.decomposition.ObservationLayout`).
        partition: ``"joints"`` (default: one agent per actuated joint, ``joint_<i>``), a name of
            MaMuJoCo's factorizations for this robot (``"2x3"``, ...), or a list of groups of
            actuator or joint names: one agent per group (``agent_<g>``), acting on its
            group's actuators in order with an action of the largest group's width (the
            entries past a smaller group are padding, ignored: ``partition.pad_mask``), and
            observing its joints' local states (:mod:`smile_marl.envs.partitions`).
        per_agent_ctrl_cost: if True, agent ``i``'s reward is the team reward with the control
            cost replaced by its own, ``-ctrl_cost_weight * a_i**2`` (deviates from
            Gymnasium; off by default).
        **robot_kwargs: the robot's Gymnasium v5 arguments (``ctrl_cost_weight``, ...).
    """

    robot_cls: ClassVar[type[Robot]]
    env_id: ClassVar[str]
    metadata: ClassVar[dict[str, Any]] = {
        "render_modes": list(_RENDER_MODES),
        "is_parallelizable": True,
    }

    def __init__(
        self,
        *,
        max_cycles: int = 1000,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        camera_id: int | None = None,
        camera_name: str | None = None,
        max_geom: int = 1000,
        visual_options: dict[int, bool] | None = None,
        per_agent_ctrl_cost: bool = False,
        state_dtype: str = "float64",
        obs_k: int = 0,
        partition: Any = "joints",
        **robot_kwargs: Any,
    ) -> None:
        EzPickle.__init__(
            self,
            max_cycles=max_cycles,
            render_mode=render_mode,
            width=width,
            height=height,
            camera_id=camera_id,
            camera_name=camera_name,
            max_geom=max_geom,
            visual_options=visual_options,
            per_agent_ctrl_cost=per_agent_ctrl_cost,
            state_dtype=state_dtype,
            obs_k=obs_k,
            partition=partition,
            **robot_kwargs,
        )
        if state_dtype not in ("float64", "float32"):
            raise ValueError(f"state_dtype must be 'float64' or 'float32', got {state_dtype!r}")
        if render_mode is not None and render_mode not in (*_RENDER_MODES, "human"):
            raise ValueError(
                f"render_mode must be None, 'human' or one of {list(_RENDER_MODES)}, "
                f"got {render_mode!r}"
            )
        self._check_max_cycles(max_cycles)
        self.robot: Robot = self.robot_cls(**robot_kwargs)
        self.model: mujoco.MjModel = self.robot.load_model()
        self.model.vis.global_.offwidth = max(self.model.vis.global_.offwidth, width)
        self.model.vis.global_.offheight = max(self.model.vis.global_.offheight, height)
        self.data = mujoco.MjData(self.model)
        self._warning_counts = self.data.warning.number  # a live view of MuJoCo's counters
        self.init_qpos = self.data.qpos.ravel().copy()
        self.init_qvel = self.data.qvel.ravel().copy()

        ignore = self.robot.params.get("ignore_actuators", ())  # a custom robot's argument
        self.decomposition = Decomposition.from_model(self.model, ignore_actuators=ignore)
        ids = self.decomposition.actuator_ids
        #: the actuators the agents drive, where not all (None: every one, in order)
        self._ctrl_ids = None if np.array_equal(ids, np.arange(self.model.nu)) else ids
        env_id = getattr(type(self), "env_id", "")
        groups = resolve_partition(self.decomposition, partition, env_id=env_id)
        #: the agents' groups of actuators (None: ``partition="joints"``, one agent per joint)
        self.partition: AgentPartition | None = (
            None if isinstance(partition, str) and partition == "joints"
            else AgentPartition.build(self.decomposition, groups)
        )  # fmt: skip
        self.layout = ObservationLayout(
            self.model, self.decomposition, self.robot.segments(self.model), obs_k=obs_k,
            partition=self.partition,
        )  # fmt: skip
        p = self.partition
        self.possible_agents: list[str] = (
            list(self.decomposition.agents) if p is None
            else [f"agent_{g}" for g in range(p.n_agents)]
        )  # fmt: skip
        #: ``[n, n]`` bool: which agents' joints are kinematically adjacent
        self.agent_adjacency = self.decomposition.adjacency if p is None else p.adjacency
        self.agents: list[str] = []
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self._n_agents = len(self.possible_agents)
        #: every agent's action width (1, or a partition's largest group)
        self.action_width = 1 if p is None else p.width
        self._action_batch_shape = (self._n_agents, self.action_width)
        self._action_index = None if p is None else p.action_index
        self._all_true = dict.fromkeys(self.possible_agents, True)
        self._all_false = dict.fromkeys(self.possible_agents, False)
        self.max_cycles = max_cycles
        self._checked_max_cycles = max_cycles
        self.per_agent_ctrl_cost = bool(per_agent_ctrl_cost)
        self.render_mode = render_mode

        lo, hi = self.decomposition.ctrl_range.T
        self._ctrl_lo, self._ctrl_hi = lo, hi
        self._ctrl_lo32, self._ctrl_hi32 = lo.astype(np.float32), hi.astype(np.float32)
        if p is None:
            self._action_spaces = {
                a: gymnasium.spaces.Box(np.float32(lo[i]), np.float32(hi[i]), (1,), np.float32)
                for i, a in enumerate(self.possible_agents)
            }
        else:  # entries past an agent's group are padding, ignored (p.pad_mask)
            self._action_spaces = {
                a: gymnasium.spaces.Box(
                    p.ctrl_low[g].astype(np.float32), p.ctrl_high[g].astype(np.float32),
                    (p.width,), np.float32,
                )
                for g, a in enumerate(self.possible_agents)
            }  # fmt: skip
        # Spaces of different agents must be distinct objects so each can be seeded on its own.
        self._observation_spaces = {
            a: gymnasium.spaces.Box(-np.inf, np.inf, (self.layout.obs_dim,), np.float32)
            for a in self.possible_agents
        }
        self._state_dtype = np.dtype(state_dtype)
        self.state_space = gymnasium.spaces.Box(
            -np.inf, np.inf, (self.layout.state_dim,), self._state_dtype
        )
        self.metadata = {
            **type(self).metadata,
            "name": getattr(type(self), "env_id", type(self).__name__),
            "render_fps": int(np.round(1.0 / self.dt)),
            "observation_layout": self.layout.as_dict(),
            "adjacency": self.agent_adjacency.copy(),
            "joint_names": dict(zip(self.possible_agents, self.decomposition.joint_names))
            if p is None
            else {
                a: tuple(self.decomposition.joint_names[j] for j in p.groups[g])
                for g, a in enumerate(self.possible_agents)
            },
        }
        self._rng, self._seed = seeding.np_random()
        self._steps = 0
        self._needs_reset = True
        self._state = self.layout.state(self.data)
        self._renderer: Any = None
        self._render_kwargs = {
            "width": width,
            "height": height,
            "camera_id": camera_id,
            "camera_name": camera_name,
            "max_geom": max_geom,
            "visual_options": visual_options,
        }

    # -- spaces ----------------------------------------------------------------------------------
    def observation_space(self, agent: str) -> gymnasium.spaces.Box:
        try:
            return self._observation_spaces[agent]
        except KeyError:
            raise ValueError(self._unknown_agent(agent)) from None

    def action_space(self, agent: str) -> gymnasium.spaces.Box:
        try:
            return self._action_spaces[agent]
        except KeyError:
            raise ValueError(self._unknown_agent(agent)) from None

    def _unknown_agent(self, agent: Any) -> str:
        return f"unknown agent {agent!r}; this env's agents are {self.possible_agents}"

    @property
    def dt(self) -> float:
        return float(self.model.opt.timestep * self.robot.frame_skip)

    @property
    def np_random(self) -> np.random.Generator:
        return self._rng

    @staticmethod
    def _check_max_cycles(value: Any) -> None:
        if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < 1:
            raise ValueError(f"max_cycles must be a positive int, got {value!r}")

    # -- core API --------------------------------------------------------------------------------
    def reset(
        self, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        """Reset as Gymnasium's ``MujocoEnv.reset`` does: same seed → same initial state."""
        if seed is not None:
            self._rng, self._seed = seeding.np_random(seed)
        mujoco.mj_resetData(self.model, self.data)
        qpos, qvel = self.robot.reset_noise(self._rng, self.init_qpos, self.init_qvel)
        self.data.qpos[:] = qpos
        self.data.qvel[:] = qvel
        mujoco.mj_forward(self.model, self.data)
        self._frame_skip = self.robot.frame_skip
        self._dt = self.dt
        if self.robot.needs_rne_post_constraint:
            mujoco.mj_rnePostConstraint(self.model, self.data)
        self.agents = self.possible_agents[:]
        self._steps = 0
        self._needs_reset = False
        self._state = self.layout.state(self.data)
        info = self._info(
            self.robot.zero_velocity(),
            dict.fromkeys(self.robot.reward_term_names(), 0.0),
            unstable=False,
        )
        return self._observations(self._state), self._per_agent_infos(info, None)

    def step(
        self, actions: dict[str, Any]
    ) -> tuple[
        dict[str, np.ndarray],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        """Step every agent's joint at once. Raises before the simulation moves on bad input."""
        if self._needs_reset:
            raise RuntimeError(
                "step() called before reset() or after the episode ended "
                "(every agent terminated or truncated); call reset() first"
            )
        action = self._validated_action(actions)
        if self._action_index is not None:  # the agents' entries → the actuators' controls
            action = action[self._action_index]
        if self.max_cycles is not self._checked_max_cycles:  # parallel_api_test assigns it
            self._check_max_cycles(self.max_cycles)
            self._checked_max_cycles = self.max_cycles
        if action.dtype == np.float32:
            action = np.minimum(np.maximum(action, self._ctrl_lo32), self._ctrl_hi32)
        else:
            action = np.minimum(np.maximum(action, self._ctrl_lo), self._ctrl_hi)

        model, data, robot = self.model, self.data, self.robot
        before = robot.position(model, data)
        warn = self._warning_counts
        bad_before = warn[_BADQPOS] + warn[_BADQVEL] + warn[_BADQACC]
        if self._ctrl_ids is None:
            data.ctrl[:] = action
        else:  # actuators left out (ignore_actuators) stay at 0
            data.ctrl[self._ctrl_ids] = action
        mujoco.mj_step(model, data, nstep=self._frame_skip)
        if robot.needs_rne_post_constraint:
            mujoco.mj_rnePostConstraint(model, data)
        after = robot.position(model, data)
        velocity = (after - before) / self._dt
        state = self.layout.state(data)
        self._steps += 1

        # MuJoCo resets a diverged simulation by itself (mj_resetData) and goes on, counting a
        # bad-qpos/qvel/qacc warning; a state that is not finite is caught here as well.
        unstable = warn[_BADQPOS] + warn[_BADQVEL] + warn[_BADQACC] != bad_before or not (
            math.isfinite(sum(state.tolist()))
        )
        if unstable:
            state = np.nan_to_num(state, nan=0.0, posinf=0.0, neginf=0.0)
            velocity = robot.zero_velocity()
            terms = dict.fromkeys(robot.reward_term_names(), 0.0)
            reward, terminated, truncated = 0.0, False, True
        else:
            reward, terms = robot.reward(velocity, action, data)
            terminated = robot.terminates(data)
            truncated = self._steps >= self.max_cycles
        self._state = state
        reward = float(reward)
        info = self._info(velocity, terms, unstable=unstable)
        infos = self._per_agent_infos(info, action)
        obs = self._observations(state)
        agents = self.agents
        if self.per_agent_ctrl_cost:
            rewards = {
                a: float(reward - terms["reward_ctrl"] + infos[a]["reward_ctrl_agent"])
                for a in agents
            }
        else:
            rewards = dict.fromkeys(agents, reward)
        terminated, truncated = bool(terminated), bool(truncated)
        terminations = (self._all_true if terminated else self._all_false).copy()
        truncations = (self._all_true if truncated else self._all_false).copy()
        if terminated or truncated:
            self.agents = []
            self._needs_reset = True
        return obs, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        """The single-robot observation, equal to Gymnasium v5's observation (float64; with
        ``state_dtype="float32"``, the same cast to float32)."""
        return self._state.astype(self._state_dtype)  # a copy, whatever the dtype

    # -- helpers ---------------------------------------------------------------------------------
    def _observations(self, state: np.ndarray) -> dict[str, np.ndarray]:
        if self.layout.padded:
            obs = self.layout.agent_observations(state)
        else:  # the common case, as it always was
            obs = state.astype(np.float32).take(self.layout.obs_index)
        return dict(zip(self.possible_agents, obs))

    def _info(self, velocity: Any, terms: dict[str, Any], *, unstable: bool) -> dict:
        info = self.robot.info(self.model, self.data, velocity)
        info.update(terms)
        info["unstable"] = unstable
        return info

    def _per_agent_infos(self, info: dict, action: np.ndarray | None) -> dict[str, dict]:
        if not self.per_agent_ctrl_cost:
            copy = info.copy
            return {a: copy() for a in self.possible_agents}
        w = self.robot.params["ctrl_cost_weight"]
        own = np.zeros(len(self.possible_agents)) if action is None else -w * np.square(action)
        if action is not None and self.partition is not None:  # an agent's: its group's
            own = np.array([own[list(g)].sum() for g in self.partition.groups])
        return {
            a: {**info, "reward_ctrl_agent": float(own[i])}
            for i, a in enumerate(self.possible_agents)
        }

    def _validated_action(self, actions: Any) -> np.ndarray:
        """``{agent: array (1,)}`` → ``[n]`` array, or a ValueError naming the agent."""
        try:  # fast path: a dict of float arrays of shape (1,), one per agent
            if len(actions) == self._n_agents:
                arr = np.array([actions[a] for a in self.possible_agents])
                if arr.shape == self._action_batch_shape and arr.dtype.kind == "f":
                    flat = arr.reshape(-1)
                    # NaN and Inf propagate through the sum; an overflow of huge finite values
                    # only sends a valid action to the slow path, which accepts it.
                    if math.isfinite(sum(flat.tolist())):
                        return flat
        except Exception:  # noqa: BLE001 - anything odd goes to the diagnosing slow path
            pass
        return self._slow_validated_action(actions)

    def _slow_validated_action(self, actions: Any) -> np.ndarray:
        error = self._diagnose(actions)
        if error is not None:
            raise ValueError(error)
        # Valid but not float arrays (lists, ints, float scalars in (1,)-lists): convert.
        return np.array(
            [np.asarray(actions[a], dtype=np.float64) for a in self.possible_agents]
        ).reshape(-1)

    def _diagnose(self, actions: Any) -> str | None:
        if not isinstance(actions, Mapping):
            return f"actions must be a dict {{agent: action}}, got {type(actions).__name__}"
        extra = [a for a in actions if a not in self._index]
        if extra:
            return f"actions for unknown agent(s) {extra}; this env's agents are {self.agents}"
        missing = [a for a in self.possible_agents if a not in actions]
        if missing:
            return (
                f"missing action for agent(s) {missing}: every live agent acts each step "
                f"(live agents: {self.agents})"
            )
        for a in self.possible_agents:
            space = self._action_spaces[a]
            try:
                v = np.asarray(actions[a])
            except Exception as err:  # noqa: BLE001 - report any conversion failure
                return f"action for agent {a!r} is not an array: {err}"
            if v.dtype.kind not in "biuf":  # bools convert to 0/1, as numpy converts them
                return f"action for agent {a!r} must be numeric like {space}, got dtype {v.dtype}"
            if v.shape != space.shape:
                return (
                    f"action for agent {a!r} must have shape {space.shape} as in {space}, "
                    f"got shape {v.shape}"
                )
            if not np.isfinite(v).all():
                return f"action for agent {a!r} is not finite: {v.tolist()} (NaN or Inf)"
        return None

    # -- rendering -------------------------------------------------------------------------------
    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gymnasium.logger.warn(
                "render() called without a render_mode; pass render_mode='rgb_array' to make()"
            )
            return None
        if self._renderer is None:
            from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer

            kw = self._render_kwargs
            self._renderer = MujocoRenderer(
                self.model,
                self.data,
                self.robot.camera_config(),
                kw["width"],
                kw["height"],
                kw["max_geom"],
                kw["camera_id"],
                kw["camera_name"],
                kw["visual_options"] or {},
            )
        return self._renderer.render(self.render_mode)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
