"""A TorchRL ``EnvBase`` over :class:`~smile_marl.envs.batched.BatchedJointsEnv`: ``N`` robots,
their joints as the ``"joint"`` agent group, in one call per step.

Keys (``N = num_envs``, ``n`` agents, ``d = L + G``, ``S`` the single-robot observation):

=====================================================  ==================  ==================
key                                                    shape               dtype
=====================================================  ==================  ==================
``("joint", "observation")``                           ``[N, n, d]``       float32
``("joint", "action")``                                ``[N, n, 1]``       float32, bounded
``("joint", "reward")``                                ``[N, n, 1]``       float32 (team)
``("joint", "done" | "terminated" | "truncated")``     ``[N, n, 1]``       bool
``"done" | "terminated" | "truncated"``                ``[N, 1]``          bool
``"state"``                                            ``[N, S]``          float32
``"episode_return"`` / ``"episode_length"``            ``[N, 1]``          float32 / int64
``"unstable"``                                         ``[N, 1]``          bool
``("info", term)`` (``reward_terms=True`` only)        ``[N, 1]``          float32
=====================================================  ==================  ==================

With ``reward_terms=True`` the ``"info"`` entries are each step's reward terms and velocities
(``reward_forward``, ``reward_ctrl``, ``reward_contact``/``reward_survive`` where the robot has
them, ``x_velocity``, ``y_velocity`` for Ant and Humanoid), the PettingZoo env's infos, as
observations (0 at a reset); they cost nothing when off, the default.

``episode_return`` and ``episode_length`` count the current episode including this step (read
them where ``done`` is set for finished episodes).

``view="robot"`` shows the same simulation as one agent acting on the whole robot, the
single-agent baseline on identical dynamics: group ``"robot"`` with one agent ``robot_0``,
``("robot", "observation")`` ``[N, 1, S]`` (the Gymnasium-v5 observation, float32) and
``("robot", "action")`` ``[N, 1, nu]`` (every actuator); other keys as above with ``n = 1``.

Partial resets follow TorchRL's ``_reset`` masks (root or ``(group, "_reset")``), as collectors
send them. Sub-env ``k`` of an env made with
``seed=s`` is the PettingZoo env after ``reset(seed=s + k)``.

``step_and_maybe_reset`` (what collectors call every step) has a fused fast path: it writes
``"next"`` and builds the next step's root TensorDict directly, the same keys and values as
TorchRL's generic ``step`` + ``step_mdp`` (tested against it), without their per-call key
walks; sub-envs that are done are reset by TorchRL's own ``maybe_reset``. The generic path runs
instead whenever something could make them differ: ``run_type_checks``, post-step-mdp hooks, a
preset ``"next"``, partial steps (``"_step"``), another device or batch size, or a subclass. The
tensordict internals it uses are listed, and pinned by a test, in
:mod:`smile_marl.torchrl.internals`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase, is_tensor_collection
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from smile_marl.envs.batched import BatchedJointsEnv

__all__ = ["JointsTorchRLEnv", "make_torchrl_env", "worker_env_makers"]

GROUP = "joint"
_DONE = ("done", "terminated", "truncated")
_ROOT_DROP = frozenset({"next", "_reset", *_DONE})  # what step_mdp leaves out of the root
_GROUP_DROP = frozenset({"_reset", "reward", *_DONE})  # ... and out of the agent group
_ROOT_NEXT = ("state", "episode_return", "episode_length", "unstable", *_DONE)  # from "next"
_GROUP_NEXT = ("observation", "done", "terminated", "truncated")  # ... into the agent group
_ROOT_SKIP = _ROOT_DROP | set(_ROOT_NEXT)  # not carried over from the root (or replaced)
_GROUP_SKIP = _GROUP_DROP | set(_GROUP_NEXT)
VIEWS = {"joints": "joint", "robot": "robot"}  # view → its agent group


class JointsTorchRLEnv(EnvBase):
    """``N`` robots of a registered smile_marl env as one TorchRL env (``batch_size=[N]``).

    Args:
        env_id: a registered ID, e.g. ``"smile/HalfCheetahJoints-v0"``.
        num_envs: ``N``.
        seed: sub-env ``k`` is seeded ``seed + k``.
        device: where the output tensors live (the simulation runs on CPU).
        nthread: simulation threads (default: the CPUs this process may use,
            :func:`smile_marl.cpus.available_cpus`).
        max_cycles: steps after which a sub-env is truncated.
        view: ``"joints"`` (one agent per joint, group ``"joint"``) or ``"robot"`` (one agent
            for the whole robot, group ``"robot"``).
        reward_terms: add ``("info", term)`` entries (the reward terms and velocities).
        **robot_kwargs: the robot's Gymnasium v5 arguments.
    """

    def __init__(
        self,
        env_id: str,
        *,
        num_envs: int = 1,
        seed: int | None = None,
        device: Any = "cpu",
        nthread: int | None = None,
        max_cycles: int = 1000,
        view: str = "joints",
        reward_terms: bool = False,
        **robot_kwargs: Any,
    ) -> None:
        if view not in VIEWS:
            raise ValueError(f"view must be one of {list(VIEWS)}, got {view!r}")
        if view == "robot" and robot_kwargs.get("partition", "joints") != "joints":
            raise ValueError(
                "partition goes with view='joints' (view='robot' is one agent for the whole robot)"
            )
        # what rebuilds this env in another process (__reduce__): the constructor's arguments
        self._init_kwargs = dict(
            num_envs=num_envs, seed=seed, device=device, nthread=nthread,
            max_cycles=max_cycles, view=view, reward_terms=reward_terms, **robot_kwargs,
        )  # fmt: skip
        self.engine = BatchedJointsEnv(
            env_id,
            num_envs,
            seed=seed,
            nthread=nthread,
            max_cycles=max_cycles,
            reward_terms=reward_terms,
            **robot_kwargs,
        )
        self._reward_terms = reward_terms  # ("info", ...) rides from "next" to the next root
        self._root_skip = _ROOT_SKIP | {"info"} if reward_terms else _ROOT_SKIP
        super().__init__(device=device, batch_size=torch.Size([num_envs]))
        self.env_id = env_id
        self.view = view
        self._seed_value = seed
        e = self.engine
        nu = len(e.decomposition.agents)
        # a partition's agents are agent_<g>: TorchRL's PettingZooWrapper names their group so
        self.group = "agent" if e.partition is not None else VIEWS[view]
        self.agent_names = list(e.agents) if view == "joints" else ["robot_0"]
        self.group_map = {self.group: list(self.agent_names)}
        self._n = len(self.agent_names)
        self._act_dim = e.action_width if view == "joints" else nu
        self._obs_dim = e.layout.obs_dim if view == "joints" else e.layout.state_dim
        #: agents in the group, each agent's observation and action widths
        self.n_group_agents, self.agent_obs_dim, self.agent_action_dim = (
            self._n,
            self._obs_dim,
            self._act_dim,
        )
        self._make_specs()
        self._action_shape = self.full_action_spec[self.group, "action"].shape
        self._group_batch = torch.Size([num_envs, self._n])
        self.layout = e.layout
        self.decomposition = e.decomposition
        #: ``[n, n]`` bool: which agents' joints are adjacent (the joints' own, but for a partition)
        self.agent_adjacency = e.agent_adjacency

    # -- pickling ------------------------------------------------------------------------------
    def __reduce__(self) -> tuple[Any, ...]:
        """Pickle (and ``copy.deepcopy``) as the constructor's arguments plus the simulation's
        state (:meth:`BatchedJointsEnv.get_state`: states, RNGs, counters): the copy, rebuilt in
        another process (a TorchRL or Ray collector's worker), continues bit for bit. MuJoCo's
        batch itself does not pickle. ``nthread=None`` stays None: the copy takes the CPUs of the
        process it is rebuilt in."""
        return (_rebuild, (self.env_id, self._init_kwargs, self.engine.get_state()))

    # -- specs ---------------------------------------------------------------------------------
    def _make_specs(self) -> None:
        e, dev, G = self.engine, self.device, self.group
        N, n, d, S, a = e.num_envs, self._n, self._obs_dim, e.layout.state_dim, self._act_dim
        low, high = (e.ctrl_low, e.ctrl_high) if e.partition is None else (
            e.partition.ctrl_low, e.partition.ctrl_high
        )  # fmt: skip
        lo = torch.as_tensor(low, dtype=torch.float32).reshape(n, a).expand(N, n, a)
        hi = torch.as_tensor(high, dtype=torch.float32).reshape(n, a).expand(N, n, a)

        def flag(*shape: int) -> Categorical:
            return Categorical(n=2, shape=torch.Size(shape), dtype=torch.bool, device=dev)

        self.full_observation_spec = Composite(
            {
                G: Composite(
                    {"observation": Unbounded((N, n, d), dtype=torch.float32, device=dev)},
                    shape=(N, n),
                ),
                "state": Unbounded((N, S), dtype=torch.float32, device=dev),
                "episode_return": Unbounded((N, 1), dtype=torch.float32, device=dev),
                "episode_length": Unbounded((N, 1), dtype=torch.int64, device=dev),
                "unstable": flag(N, 1),
            },
            shape=(N,),
        )
        if e.reward_terms:
            self.full_observation_spec["info"] = Composite(
                {k: Unbounded((N, 1), dtype=torch.float32, device=dev) for k in e.info_names},
                shape=(N,),
            )
        self.full_action_spec = Composite(
            {
                G: Composite(
                    {"action": Bounded(lo.clone(), hi.clone(), (N, n, a), device=dev)},
                    shape=(N, n),
                )
            },
            shape=(N,),
        )
        self.full_reward_spec = Composite(
            {G: Composite({"reward": Unbounded((N, n, 1), device=dev)}, shape=(N, n))},
            shape=(N,),
        )
        self.full_done_spec = Composite(
            {
                "done": flag(N, 1),
                "terminated": flag(N, 1),
                "truncated": flag(N, 1),
                G: Composite(
                    {
                        "done": flag(N, n, 1),
                        "terminated": flag(N, n, 1),
                        "truncated": flag(N, n, 1),
                    },
                    shape=(N, n),
                ),
            },
            shape=(N,),
        )

    # -- EnvBase hooks ---------------------------------------------------------------------------
    def _set_seed(self, seed: int | None) -> None:
        self.engine.seed(seed)
        self._seed_value = seed

    def _reset_mask(self, tensordict: TensorDictBase | None) -> np.ndarray | None:
        if tensordict is None:
            return None
        mask = None
        root = tensordict.get("_reset", None)
        if root is not None:
            mask = root.reshape(self.engine.num_envs, -1).any(-1)
        group = tensordict.get((self.group, "_reset"), None)
        if group is not None:
            g = group.reshape(self.engine.num_envs, -1).any(-1)
            mask = g if mask is None else mask | g
        return None if mask is None else mask.cpu().numpy()

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        mask = self._reset_mask(tensordict)
        e = self.engine
        obs = e.reset(mask)
        false = np.zeros(e.num_envs, dtype=bool)
        state = e.state()
        flags = {"unstable": false, "done": false, "terminated": false, "truncated": false}
        return self._output(obs, state.astype(np.float32), **flags)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        return self._advance(tensordict.get((self.group, "action"), None))[0]

    def _advance(self, action: Any) -> tuple[TensorDictBase, bool]:
        """``_step`` for the action tensor, and whether any sub-env is done (from the engine's
        flags, so the fused path need not test a tensor; returned, not stored on the env, whose
        nn.Module setattr is slow)."""
        key = (self.group, "action")
        if action is None:
            spec = self.full_action_spec[key]
            raise ValueError(f"the input TensorDict has no {key}; expected a tensor as in {spec}")
        if not isinstance(action, torch.Tensor):
            raise ValueError(f"{key} must be a tensor, got {type(action).__name__}")
        if action.shape != self._action_shape:
            spec = self.full_action_spec[key]
            raise ValueError(
                f"{key} must have shape {tuple(spec.shape)} as in {spec}, got {tuple(action.shape)}"
            )
        if not action.is_floating_point():
            raise ValueError(f"{key} must be floating point, got {action.dtype}")
        action = action.detach()
        if not action.is_cpu:
            action = action.cpu()
        out = self.engine.advance(action.numpy().reshape(self.engine.num_envs, -1))
        td = self._output(
            out.observation,
            out.state32,
            unstable=out.unstable,
            done=out.done,
            terminated=out.terminated,
            truncated=out.truncated,
            reward=out.reward,
            info=out.info,
        )
        return td, out.any_done

    # -- step_and_maybe_reset, fused --------------------------------------------------------
    def _fast_step_ok(self, tensordict: TensorDictBase) -> bool:
        if type(tensordict) is not TensorDict or type(self) is not JointsTorchRLEnv:
            return False
        entries = tensordict._tensordict  # (a plain TensorDict's own entries)
        return (
            not self.run_type_checks
            and self._post_step_mdp_hooks is None
            and not self.__dict__.get("_torchrl_native_autoreset", False)
            and tensordict._device == self.device
            and tensordict._batch_size == self.batch_size
            and "next" not in entries
            and "_step" not in entries
        )

    def _step_and_maybe_reset(
        self, tensordict: TensorDictBase
    ) -> tuple[TensorDictBase, TensorDictBase]:
        if not self._fast_step_ok(tensordict):
            return super()._step_and_maybe_reset(tensordict)
        return self._fused_step_and_maybe_reset(tensordict)

    def _fused_step_and_maybe_reset(
        self,
        tensordict: TensorDictBase,
        *,
        transform: Any = None,
        resetter: EnvBase | None = None,
    ) -> tuple[TensorDictBase, TensorDictBase]:
        """The fused path, for a ``tensordict`` that :meth:`_fast_step_ok` accepted.

        ``transform(tensordict, next)`` (a wrapper's ``Transform._step``) may rewrite the step's
        output before the next root is built; ``resetter`` (default: this env) is the env whose
        ``maybe_reset`` resets done sub-envs, so that a wrapper's resets go through its own
        transforms too."""
        group = tensordict._tensordict.get(self.group)  # (a TensorDict: see _fast_step_ok)
        action = None if group is None else group.get("action", None)
        nxt, any_done = self._advance(action)  # validates the action before stepping
        if transform is not None:
            nxt = transform(tensordict, nxt)
        tensordict._set_str("next", nxt, validated=True, inplace=False, non_blocking=False)
        root = self._next_root(tensordict, nxt)
        if any_done:
            root = (self if resetter is None else resetter).maybe_reset(root)
        return tensordict, root

    def _next_root(self, tensordict: TensorDictBase, nxt: TensorDictBase) -> TensorDictBase:
        """``step_mdp(tensordict)`` for this env's keys: the root's entries (the action and the
        policy's outputs included) except ``"next"``, done, reward and ``_reset`` entries, then
        every observation and done entry of ``nxt``."""
        G = self.group
        out: dict[str, Any] = {}
        for key, value in tensordict._tensordict.items():  # (a TensorDict: see _fast_step_ok)
            if key in self._root_skip or key == G:  # the group is rebuilt below
                continue
            out[key] = value.copy() if is_tensor_collection(value) else value
        group_in = tensordict._get_str(G, None)
        group = {}
        if group_in is not None:
            for key, value in group_in.items():
                if key not in _GROUP_SKIP:
                    group[key] = value.copy() if is_tensor_collection(value) else value
        g_next = nxt._get_str(G, None)
        for key in _GROUP_NEXT:
            group[key] = g_next._get_str(key, None)
        out[G] = TensorDict._new_unsafe(
            group, batch_size=self._group_batch, device=self.device, nested=False
        )
        for key in _ROOT_NEXT:
            out[key] = nxt._get_str(key, None)
        if self._reward_terms:  # a structure of its own, as step_mdp gives it: a reset below
            # replaces its entries in the root without touching the step's "next"
            out["info"] = nxt._get_str("info", None).copy()
        return TensorDict._new_unsafe(
            out, batch_size=self.batch_size, device=self.device, nested=False
        )

    def _step_proc_data(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        # EnvBase's version reshapes rewards and fills in missing done keys by walking the specs
        # (its cost: docs/benchmarks.md). _step already writes every reward and done key with
        # its spec's shape, so there is nothing to complete; with run_type_checks, defer to
        # TorchRL.
        if self.run_type_checks:
            return super()._step_proc_data(next_tensordict)
        return next_tensordict

    def _output(
        self,
        obs: np.ndarray,
        state32: np.ndarray,
        *,
        unstable: np.ndarray,
        done: np.ndarray,
        terminated: np.ndarray,
        truncated: np.ndarray,
        reward: np.ndarray | None = None,
        info: dict[str, np.ndarray] | None = None,
    ) -> TensorDictBase:
        """The step's (or reset's) TensorDict from the engine's ``[N]`` / ``[N, ...]`` arrays,
        each of which this TensorDict then owns (``torch.from_numpy`` shares their memory)."""
        e = self.engine
        N, n = e.num_envs, self._n

        def col(x: np.ndarray) -> torch.Tensor:  # [N] → [N, 1], a view of x
            return torch.from_numpy(x[:, None])

        def agents(x: torch.Tensor) -> torch.Tensor:  # [N, 1] → [N, n, 1], a view of x
            return x.as_strided((N, n, 1), (x.stride(0), 0, 0))  # (what expand gives, faster)

        done_t, term_t, trunc_t = col(done), col(terminated), col(truncated)
        if self.view == "robot":  # the whole robot's observation: its Gymnasium-v5 state
            obs = state32.reshape(N, 1, -1)
        group = {
            "observation": torch.from_numpy(obs),
            "done": agents(done_t),
            "terminated": agents(term_t),
            "truncated": agents(trunc_t),
        }
        if reward is not None:  # the team reward, shared by every agent
            group["reward"] = agents(col(reward.astype(np.float32)))
        # Every entry is built here with the spec's shape and dtype (check_env_specs verifies
        # it), so the unchecked constructor is safe and saves a third of this function's time;
        # nested=False: the values are tensors and TensorDicts already (no walk over the keys).
        # On CPU the TensorDicts carry the env's device (so step_and_maybe_reset needs no
        # .to()); elsewhere the CPU tensors are built here and moved once.
        device = self.device
        cpu = device is None or device.type == "cpu"
        dev = device if cpu else None
        root = {
            self.group: TensorDict._new_unsafe(
                group, batch_size=self._group_batch, device=dev, nested=False
            ),
            "state": torch.from_numpy(state32),
            "episode_return": col(e.returns.astype(np.float32)),
            "episode_length": col(e.steps.copy()),
            "unstable": col(unstable),
            "done": done_t,
            "terminated": term_t,
            "truncated": trunc_t,
        }
        if e.reward_terms:  # the step's terms, or zeros at a reset
            values = info or {k: np.zeros(N) for k in e.info_names}
            root["info"] = TensorDict._new_unsafe(
                {k: col(values[k].astype(np.float32)) for k in e.info_names},
                batch_size=self.batch_size,
                device=dev,
                nested=False,
            )
        td = TensorDict._new_unsafe(root, batch_size=self.batch_size, device=dev, nested=False)
        return td if cpu else td.to(device)

    def close(self, *, raise_if_closed: bool = True) -> None:
        self.engine.close()
        super().close(raise_if_closed=raise_if_closed)


def _rebuild(env_id: str, kwargs: dict[str, Any], state: dict[str, Any]) -> JointsTorchRLEnv:
    env = JointsTorchRLEnv(env_id, **kwargs)
    env.engine.set_state(state)
    return env


def make_torchrl_env(
    env_id: str,
    *,
    num_envs: int = 1,
    seed: int | None = None,
    device: Any = "cpu",
    **kwargs: Any,
) -> JointsTorchRLEnv:
    """``N`` robots of ``env_id`` as a TorchRL env with ``batch_size=[num_envs]``.

    See :class:`JointsTorchRLEnv` for the keys; extra kwargs are the robot's arguments, ``view``,
    ``reward_terms``,
    ``max_cycles`` and ``nthread``.
    """
    return JointsTorchRLEnv(env_id, num_envs=num_envs, seed=seed, device=device, **kwargs)


def worker_env_makers(
    env_id: str, workers: int, *, num_envs: int = 1, seed: int = 0, **kwargs: Any
) -> list[Any]:
    """One env constructor per collector worker, each with a seed range of its own: worker ``k``
    builds ``make_torchrl_env(env_id, num_envs=num_envs, seed=seed + k * num_envs, **kwargs)``,
    so its sub-env ``j`` is the PettingZoo env seeded ``seed + k * num_envs + j`` and no two
    workers collect the same episodes. For TorchRL's ``MultiSyncCollector``/``MultiaSyncCollector``
    and ``RayCollector`` (which also take env instances: an env pickles with its state)::

        collector = MultiSyncCollector(worker_env_makers("smile/HopperJoints-v0", 2, num_envs=8),
                                       policy, frames_per_batch=4096, total_frames=-1)

    Each maker is a ``functools.partial`` (picklable: it crosses process boundaries)."""
    import functools

    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive int, got {workers!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be a non-negative int, got {seed!r}")
    return [
        functools.partial(
            make_torchrl_env, env_id, num_envs=num_envs, seed=seed + k * num_envs, **kwargs
        )
        for k in range(workers)
    ]
