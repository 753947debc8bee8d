"""Many robots of one smile_marl env, stepped in one call, as numpy arrays.

:class:`BatchedJointsEnv` runs ``num_envs`` copies of a registered joint-agent robot on MuJoCo's
``mujoco.batch.Batch`` (a persistent thread pool over the simulations, bit-identical to a loop
over one ``MjData`` each). It shares the robot spec, the observation layout and the reward code
with the PettingZoo env (:mod:`smile_marl.envs.joints_env`), so sub-env ``k`` of an env seeded
``s`` follows exactly the trajectory of the PettingZoo env after ``reset(seed=s + k)`` given the
same actions. No framework is needed; :mod:`smile_marl.torchrl` wraps it for TorchRL.

Example:
    >>> import numpy as np
    >>> from smile_marl.envs.batched import BatchedJointsEnv
    >>> env = BatchedJointsEnv("smile/HalfCheetahJoints-v0", num_envs=4, seed=0)
    >>> obs = env.reset()
    >>> obs.shape
    (4, 6, 7)
    >>> out = env.step(np.zeros((4, 6), dtype=np.float32))
    >>> out.observation.shape, out.reward.shape
    ((4, 6, 7), (4,))
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import mujoco
import numpy as np
from gymnasium.utils import seeding
from mujoco import batch as mj_batch

import smile_marl.envs.registry as registry
from smile_marl.cpus import available_cpus
from smile_marl.envs.joints_env import JointsEnv

__all__ = ["BatchStep", "BatchedJointsEnv"]

# MuJoCo's bad-qpos, bad-qvel and bad-qacc warnings are consecutive: one slice reads all three.
_BAD = slice(int(mujoco.mjtWarning.mjWARN_BADQPOS), int(mujoco.mjtWarning.mjWARN_BADQACC) + 1)
assert {int(mujoco.mjtWarning.mjWARN_BADQVEL)} < set(range(_BAD.start, _BAD.stop))
_add_reduce = np.add.reduce


@dataclass
class BatchStep:
    """One step of every sub-env (arrays with leading dimension ``num_envs``)."""

    observation: np.ndarray  # [N, n, L + G] float32
    state: np.ndarray  # [N, S] float64, each robot's Gymnasium-v5 observation
    reward: np.ndarray  # [N] float64, the team reward
    terminated: np.ndarray  # [N] bool
    truncated: np.ndarray  # [N] bool (time limit, or an unstable simulation)
    unstable: np.ndarray  # [N] bool, the simulation diverged and MuJoCo reset it
    episode_return: np.ndarray  # [N] float64, the return so far in each sub-env's episode
    episode_length: np.ndarray  # [N] int64
    info: dict[str, np.ndarray] | None = None  # reward_terms=True: {term: [N] float64}


class _Advance(NamedTuple):
    """:meth:`BatchedJointsEnv.advance`'s result: :class:`BatchStep`'s arrays without the
    episode counters, plus what wrappers would otherwise recompute."""

    observation: np.ndarray  # [N, n, L + G] float32
    state: np.ndarray  # [N, S] float64
    state32: np.ndarray  # [N, S] float32, the same values
    reward: np.ndarray  # [N] float64
    terminated: np.ndarray  # [N] bool
    truncated: np.ndarray  # [N] bool
    unstable: np.ndarray  # [N] bool
    done: np.ndarray  # [N] bool, terminated | truncated
    any_done: bool
    info: dict[str, np.ndarray] | None = None  # reward_terms=True: {term: [N] float64}


class _Fields:
    """MjData-like access to the batch: live ``[N, ...]`` arrays, one attribute per field."""

    def __init__(self, batch: mj_batch.Batch, names: Sequence[str]) -> None:
        for name in names:
            setattr(self, name, batch.bind(name))


class BatchedJointsEnv:
    """``num_envs`` robots of a registered smile_marl env in one simulation batch.

    Args:
        env_id: a registered ID, e.g. ``"smile/HalfCheetahJoints-v0"``.
        num_envs: ``N``, the number of robots.
        seed: sub-env ``k`` draws its reset noise from ``np_random(seed + k)``; ``None`` for
            fresh entropy.
        nthread: simulation threads (default: the CPUs this process may use,
            :func:`smile_marl.cpus.available_cpus`).
        max_cycles: steps after which a sub-env is truncated.
        reward_terms: also return each step's reward terms and velocities
            (:attr:`info_names`: ``reward_forward``, ``reward_ctrl``, ``reward_contact``,
            ``reward_survive`` as the robot has them, then ``x_velocity`` (and ``y_velocity``)),
            the values the PettingZoo env puts in its infos, as ``BatchStep.info``; they are 0 in
            a sub-env whose simulation diverged, as its reward is.
        **robot_kwargs: the robot's Gymnasium v5 arguments, as for :func:`smile_marl.make`.

    Raises:
        ValueError: unknown env id, bad ``num_envs``/``nthread``, or bad robot arguments.
    """

    def __init__(
        self,
        env_id: str,
        num_envs: int,
        *,
        seed: int | None = None,
        nthread: int | None = None,
        max_cycles: int = 1000,
        reward_terms: bool = False,
        **robot_kwargs: Any,
    ) -> None:
        if not isinstance(reward_terms, bool):
            raise ValueError(f"reward_terms must be True or False, got {reward_terms!r}")
        if (
            not isinstance(num_envs, (int, np.integer))
            or isinstance(num_envs, bool)
            or num_envs < 1
        ):
            raise ValueError(f"num_envs must be a positive int, got {num_envs!r}")
        pettingzoo_only = ("per_agent_ctrl_cost", "render_mode", "state_dtype")
        if any(k in robot_kwargs for k in pettingzoo_only):
            raise ValueError(
                "the batched env takes the robot's arguments and max_cycles only "
                "(per_agent_ctrl_cost, state_dtype and rendering belong to the PettingZoo env)"
            )
        nthread = available_cpus() if nthread is None else nthread
        if not isinstance(nthread, int) or nthread < 1:
            raise ValueError(f"nthread must be a positive int, got {nthread!r}")
        self.nthread = nthread  # simulation threads asked for (the batch uses up to num_envs)
        self.env_id = env_id
        self.template: JointsEnv = registry.make(env_id, max_cycles=max_cycles, **robot_kwargs)
        t = self.template
        self.robot, self.model = t.robot, t.model
        self.layout, self.decomposition = t.layout, t.decomposition
        self.agents: list[str] = list(t.possible_agents)
        self.num_envs, self.n_agents = int(num_envs), len(self.agents)
        self.partition = t.partition  # None: one agent per joint
        self.agent_adjacency = t.agent_adjacency
        #: every agent's action width (1, or a partition's largest group)
        self.action_width = t.action_width
        ids = t._ctrl_ids
        self._ctrl_ids: list[int] | None = None if ids is None else [int(i) for i in ids]
        self.max_cycles = max_cycles
        self.reward_terms = reward_terms
        planar = self.robot.position_dims == 1
        velocities = ("x_velocity",) if planar else ("x_velocity", "y_velocity")
        #: the names of ``BatchStep.info`` with ``reward_terms=True``
        self.info_names: tuple[str, ...] = (*self.robot.reward_term_names(), *velocities)
        self.dt = t.dt
        self._frame_skip = self.robot.frame_skip
        self._rne = self.robot.needs_rne_post_constraint
        self._batch = mj_batch.Batch(
            self.model, self.num_envs, nthread=min(nthread, self.num_envs), persistent=self._rne
        )
        fields = {"qpos", "qvel", "ctrl", *self.robot.batch_fields}
        fields |= {seg.field for seg in self.layout.segments}
        fields.discard("cfrc_ext")  # computed here, by mj_rnePostConstraint, as the env does
        self.fields = _Fields(self._batch, sorted(fields))
        if self._rne:
            self.fields.cfrc_ext = np.zeros((self.num_envs, self.model.nbody, 6))
            self._scratch = mujoco.MjData(self.model)
        # [N, mjNWARNING, (lastinfo, number)] → a live [N, 3] view of the bad-state counters
        self._warnings = self._batch.warning  # [N, mjNWARNING, (lastinfo, number)], live
        self._bad_counts = self._warnings[:, _BAD, 1]
        self.ctrl_low, self.ctrl_high = self.decomposition.ctrl_range.T
        self._low32, self._high32 = (
            self.ctrl_low.astype(np.float32),
            self.ctrl_high.astype(np.float32),
        )
        self._init_qpos, self._init_qvel = t.init_qpos, t.init_qvel
        self._rngs: list[np.random.Generator] = []
        self.seed(seed)
        self._all = np.arange(self.num_envs)
        self._steps = np.zeros(self.num_envs, dtype=np.int64)
        self._returns = np.zeros(self.num_envs)
        self._needs_reset = np.ones(self.num_envs, dtype=bool)
        self._reset_pending = True  # _needs_reset.any(), kept as a bool for the step's check
        self._state = np.zeros((self.num_envs, self.layout.state_dim))
        # The progress position each sub-env's next step starts from (see get_state).
        self._position = np.asarray(self.robot.position(self.model, self.fields))
        self._sync_counters()  # sets _bad_rows and _warning_total

    # -- seeding and reset ---------------------------------------------------------------------
    def seed(self, seed: int | None) -> None:
        """Sub-env ``k`` draws from ``np_random(seed + k)`` (as the PettingZoo env after
        ``reset(seed=seed + k)``); ``None``: fresh entropy for each."""
        if seed is not None and (not isinstance(seed, (int, np.integer)) or seed < 0):
            raise ValueError(f"seed must be a non-negative int or None, got {seed!r}")
        self._rngs = [
            seeding.np_random(None if seed is None else int(seed) + k)[0]
            for k in range(self.num_envs)
        ]

    def reset(self, ids: Sequence[int] | np.ndarray | None = None) -> np.ndarray:
        """Reset the sub-envs ``ids`` (a boolean mask ``[N]`` or indices; ``None``: all).

        Returns the observations of **every** sub-env, ``[N, n, L + G]`` float32.
        """
        idx = self._ids(ids)
        if idx.size:
            b = self._batch
            b.reset(idx, stage=mujoco.mjtStage.mjSTAGE_NONE)
            qpos, qvel = self.fields.qpos, self.fields.qvel
            for k in idx.tolist():
                qpos[k], qvel[k] = self.robot.reset_noise(
                    self._rngs[k], self._init_qpos, self._init_qvel
                )
            b.forward(idx)
            if self._rne:
                self._rne_post_constraint(idx)
            self._position[idx] = self.robot.position(self.model, self.fields)[idx]
            self._sync_counters()
            self._steps[idx] = 0
            self._returns[idx] = 0.0
            self._needs_reset[idx] = False
            self._reset_pending = bool(self._needs_reset.any())
            self._state[idx] = self.layout.state(self.fields)[idx]
        return self.layout.agent_observations(self._state)

    def _ids(self, ids: Any) -> np.ndarray:
        if ids is None:
            return np.arange(self.num_envs)
        arr = np.asarray(ids)
        if arr.dtype == bool:
            if arr.shape != (self.num_envs,):
                raise ValueError(f"reset mask must have shape ({self.num_envs},), got {arr.shape}")
            return np.flatnonzero(arr)
        if (
            arr.ndim != 1
            or arr.dtype.kind not in "iu"
            or (arr.size and (arr.min() < 0 or arr.max() >= self.num_envs))
        ):
            raise ValueError(f"reset ids must be indices in [0, {self.num_envs}), got {ids!r}")
        return arr.astype(np.int64)

    def _rne_post_constraint(self, idx: np.ndarray) -> None:
        # Gymnasium calls mj_rnePostConstraint after every step (for cfrc_ext); so do we, per sim.
        scratch, cfrc = self._scratch, self.fields.cfrc_ext
        for k in idx.tolist():
            self._batch.get_data(k, scratch)
            mujoco.mj_rnePostConstraint(self.model, scratch)
            cfrc[k] = scratch.cfrc_ext

    # -- step ------------------------------------------------------------------------------------
    def check_action(self, action: Any) -> np.ndarray:
        """``[N, n, A]`` or ``[N, n * A]`` finite numbers (``A``: :attr:`action_width`, 1 but
        for a partition) → the ``[N, nu]`` float controls, or a ValueError naming the expected
        shape or the first offending sub-env and agent."""
        arr = np.asarray(action)
        n, N, A = self.n_agents, self.num_envs, self.action_width
        if arr.shape == (N, n, A):
            arr = arr.reshape(N, n * A)
        if arr.shape != (N, n * A):
            expected = f"({N}, {n}, 1) or ({N}, {n}) (num_envs, agents[, 1])" if A == 1 else (
                f"({N}, {n}, {A}) or ({N}, {n * A}) (num_envs, agents, action width)"
            )  # fmt: skip
            raise ValueError(f"action must have shape {expected}, got {arr.shape}")
        if arr.dtype.kind not in "fiu":
            raise ValueError(f"action must be a float array, got dtype {arr.dtype}")
        if arr.dtype.kind != "f":
            arr = arr.astype(np.float64)
        if not np.isfinite(np.add.reduce(arr, None)):  # cheap test; then find the culprit
            bad = ~np.isfinite(arr)
            if bad.any():  # (a sum of huge finite values can overflow: that is no error)
                k, i = (int(v) for v in np.argwhere(bad)[0])
                raise ValueError(
                    f"non-finite action in sub-env {k}, agent {self.agents[i // A]!r} "
                    f"({int(bad.sum())} non-finite value(s) in all); nothing was stepped"
                )
        if self.partition is not None:  # the agents' entries → the actuators' controls
            arr = arr.take(self.partition.action_index, axis=1)  # C order, as the PZ env sums
        return arr

    def step(self, action: Any) -> BatchStep:
        """Step every sub-env once. Sub-envs that ended must be reset (see :meth:`reset`)."""
        r = self.advance(action)
        return BatchStep(
            observation=r.observation,
            state=r.state,
            reward=r.reward,
            terminated=r.terminated,
            truncated=r.truncated,
            unstable=r.unstable,
            episode_return=self._returns.copy(),
            episode_length=self._steps.copy(),
            info=r.info,
        )

    def advance(self, action: Any) -> _Advance:
        """:meth:`step`'s work, for wrappers: the new arrays of this step (each one the caller's
        to keep) plus the float32 state and whether any sub-env ended. Read the episode counters
        from :attr:`returns` and :attr:`steps` (live arrays: copy what you keep)."""
        a = self.check_action(action)
        if self._reset_pending:
            k = int(np.flatnonzero(self._needs_reset)[0])
            raise RuntimeError(
                f"sub-env {k} ended its episode (or was never reset); reset it before stepping "
                f"({int(self._needs_reset.sum())} sub-env(s) need a reset)"
            )
        if a.dtype == np.float32:
            a = np.minimum(np.maximum(a, self._low32), self._high32)
        else:
            a = np.minimum(np.maximum(a, self.ctrl_low), self.ctrl_high)
        model, robot, f = self.model, self.robot, self.fields
        before = self._position
        if self._ctrl_ids is None:
            f.ctrl[:] = a
        else:  # actuators left out (ignore_actuators) stay at 0
            f.ctrl[:, self._ctrl_ids] = a
        self._batch.step(nstep=self._frame_skip)
        if self._rne:
            self._rne_post_constraint(self._all)
        after = robot.position(model, f)
        self._position = after
        velocity = (after - before) / self.dt
        state = self.layout.state(f)
        unstable = self._unstable(state)
        reward, terms = robot.reward(velocity, a, f)
        reward = np.asarray(reward, dtype=np.float64)
        info = self._info(terms, velocity) if self.reward_terms else None
        terminated = robot.terminates(f)
        if not isinstance(terminated, np.ndarray):  # a robot that never terminates
            terminated = (np.ones if terminated else np.zeros)(self.num_envs, dtype=bool)
        self._steps += 1
        truncated = self._steps >= self.max_cycles
        if unstable is None:
            unstable = np.zeros(self.num_envs, dtype=bool)
        else:
            state[unstable] = np.nan_to_num(state[unstable], nan=0.0, posinf=0.0, neginf=0.0)
            reward[unstable] = 0.0
            if info is not None:
                for values in info.values():
                    values[unstable] = 0.0
            terminated[unstable] = False
            truncated = truncated | unstable
        self._state = state
        self._returns += reward
        ended = terminated | truncated
        self._needs_reset |= ended
        any_done = self._reset_pending = bool(ended.any())  # (none needed a reset before)
        state32 = state.astype(np.float32)
        return _Advance(
            observation=self.layout.agent_observations(state32),
            state=state,
            state32=state32,
            reward=reward,
            terminated=terminated,
            truncated=truncated,
            unstable=unstable,
            done=ended,
            any_done=any_done,
            info=info,
        )

    def _info(self, terms: dict[str, Any], velocity: np.ndarray) -> dict[str, np.ndarray]:
        """``{name: [N] float64}`` in :attr:`info_names` order (fresh arrays)."""
        N = self.num_envs
        out = {k: np.array(np.broadcast_to(terms[k], (N,)), dtype=np.float64) for k in terms}
        v = np.asarray(velocity, dtype=np.float64).reshape(N, -1)
        out["x_velocity"] = v[:, 0].copy()
        if v.shape[1] > 1:
            out["y_velocity"] = v[:, 1].copy()
        return {k: out[k] for k in self.info_names}

    def _unstable(self, state: np.ndarray) -> np.ndarray | None:
        """``[N]`` sub-envs whose simulation diverged in this step (MuJoCo's bad-state counters
        moved, or a non-finite state), or ``None`` when none did (one test for the whole batch
        in the common case)."""
        total = int(_add_reduce(self._warnings, None))  # every warning: one contiguous sum
        unstable = None
        if total != self._warning_total:  # some warning fired: did a bad-state counter move?
            rows = _add_reduce(self._bad_counts, -1)
            unstable = rows != self._bad_rows
            self._bad_rows, self._warning_total = rows, total
        if not np.isfinite(_add_reduce(state, None)):  # NaN and Inf propagate into the sum
            rows_bad = ~np.isfinite(_add_reduce(state, -1))  # (a huge finite sum can overflow)
            unstable = rows_bad if unstable is None else unstable | rows_bad
        if unstable is not None and not unstable.any():
            return None
        return unstable

    def _sync_counters(self) -> None:
        """Re-read the bad-state counters (after a reset or a restore)."""
        self._bad_rows = _add_reduce(self._bad_counts, -1)
        self._warning_total = int(_add_reduce(self._warnings, None))

    @property
    def returns(self) -> np.ndarray:
        """``[N]`` float64, each sub-env's return so far in its episode (live: copy to keep)."""
        return self._returns

    @property
    def steps(self) -> np.ndarray:
        """``[N]`` int64, each sub-env's steps so far in its episode (live: copy to keep)."""
        return self._steps

    def state(self) -> np.ndarray:
        """Each robot's single-robot observation, ``[N, S]`` float64."""
        return self._state.copy()

    def episode_stats(self) -> tuple[np.ndarray, np.ndarray]:
        """``(return, length)`` of each sub-env's current episode so far, ``[N]`` each."""
        return self._returns.copy(), self._steps.copy()

    def get_data(self, k: int, data: mujoco.MjData) -> None:
        """Sub-env ``k``'s simulation state in ``data`` (an ``MjData`` of :attr:`model`), with
        ``mj_forward`` run on it: positions, contacts and velocities of that state, to inspect
        one robot as a single-robot env's ``env.data``. The batch keeps states, not derived
        fields, so these are recomputed (they may differ in the last bits from the values the
        step used, e.g. contacts, which a step detects before it integrates). Changes nothing
        in the batch."""
        is_int = isinstance(k, (int, np.integer)) and not isinstance(k, bool)
        if not is_int or not 0 <= k < self.num_envs:
            raise ValueError(f"sub-env index must be an int in [0, {self.num_envs}), got {k!r}")
        if not isinstance(data, mujoco.MjData):
            raise ValueError(f"data: expected a mujoco.MjData of this env's model, got {data!r}")
        self._batch.get_data(int(k), data)
        mujoco.mj_forward(self.model, data)

    # -- checkpoints -----------------------------------------------------------------------------
    def get_state(self) -> dict[str, Any]:
        """Everything that determines the future: simulation rows, RNGs, counters (picklable)."""
        state = {
            "rows": self._batch.state.copy(),
            "rngs": [rng.bit_generator.state for rng in self._rngs],
            "steps": self._steps.copy(),
            "returns": self._returns.copy(),
            "needs_reset": self._needs_reset.copy(),
            "obs_state": self._state.copy(),
            # The progress position the next step starts from: derived fields (Ant's xpos) lag
            # one substep behind the state, so recomputing them after a restore would differ.
            "position": self._position.copy(),
        }
        if self._rne:
            state["cfrc_ext"] = self.fields.cfrc_ext.copy()
        return state

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore :meth:`get_state`'s snapshot (same env id, ``num_envs`` and arguments)."""
        rows = np.asarray(state["rows"])
        if rows.shape != self._batch.state.shape:
            raise ValueError(
                f"snapshot has simulation rows {rows.shape}, this env {self._batch.state.shape} "
                "(another robot or num_envs?)"
            )
        self._batch.state[:] = rows
        self._batch.forward()  # derived fields for the restored states (see "position")
        self._position = np.array(state["position"], dtype=np.float64)
        self._sync_counters()
        for rng, s in zip(self._rngs, state["rngs"]):
            rng.bit_generator.state = s
        self._steps[:] = state["steps"]
        self._returns[:] = state["returns"]
        self._needs_reset[:] = state["needs_reset"]
        self._reset_pending = bool(self._needs_reset.any())
        self._state[:] = state["obs_state"]
        if self._rne:
            self.fields.cfrc_ext[:] = state["cfrc_ext"]

    def close(self) -> None:
        self._batch = None  # type: ignore[assignment]
