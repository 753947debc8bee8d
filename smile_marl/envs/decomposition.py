"""MjModel → agents: the SMILE decomposition of a robot into one agent per actuated joint.

This is the one module that reads MJCF structure. It answers three questions:

* **Who are the agents?** One per actuator that moves hinge or slide joints (a joint
  actuator: its joint; a tendon actuator: a fixed tendon's joints, or the joints a spatial
  tendon spans between the bodies of its sites; :attr:`Decomposition.agent_joints`), named
  ``joint_0 … joint_{n-1}`` in actuator order (TorchRL's PettingZoo wrapper groups such names as
  ``"joint"`` with no configuration).
* **Who is next to whom?** :attr:`Decomposition.adjacency`, the kinematic-tree adjacency between
  the agents' joints: two agents are adjacent when joints of theirs touch the same rigid link
  (a joint joins its parent link to its child link; bodies welded to their parent belong to the
  parent's link).
* **Where does each agent's state sit in the robot's observation?** :class:`ObservationLayout`
  maps every element of the single-robot observation (the *state*, equal to Gymnasium's v5
  observation) to the agents that own it. Elements owned by no agent (the root joint, bodies
  without an actuated joint) form the global state ``s_g``. Each agent observes
  ``s_i ⊕ s_g``, one gather from the state vector.

Example:
    >>> from smile_marl.envs.decomposition import Decomposition
    >>> d = Decomposition.from_model("half_cheetah.xml")
    >>> d.agents[:2], d.joint_names[:2]
    (('joint_0', 'joint_1'), ('bthigh', 'bshin'))
    >>> d.adjacency.astype(int)[0]
    array([0, 1, 0, 1, 0, 0])
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

__all__ = [
    "BodySegment",
    "Decomposition",
    "DofSegment",
    "ObservationLayout",
    "QposSegment",
    "QvelSegment",
    "Segment",
    "load_model",
]

_JOINT_TYPE_NAMES = {
    int(mujoco.mjtJoint.mjJNT_FREE): "free",
    int(mujoco.mjtJoint.mjJNT_BALL): "ball",
    int(mujoco.mjtJoint.mjJNT_SLIDE): "slide",
    int(mujoco.mjtJoint.mjJNT_HINGE): "hinge",
}
_SUPPORTED_JOINTS = (int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_HINGE))


def gymnasium_asset(xml_file: str) -> str:
    """Path of an XML file shipped with Gymnasium's MuJoCo envs (or ``xml_file`` if it exists)."""
    if os.path.exists(xml_file):
        return xml_file
    import gymnasium.envs.mujoco as gym_mujoco

    path = os.path.join(os.path.dirname(gym_mujoco.__file__), "assets", xml_file)
    if not os.path.exists(path):
        raise ValueError(
            f"xml_file {xml_file!r} is neither an existing path nor one of Gymnasium's MuJoCo "
            f"assets (looked in {os.path.dirname(path)})"
        )
    return path


_SHIPPED_DEPRECATIONS = ("compiler attribute 'settotalmass' is deprecated",)


def compile_xml_path(path: str) -> mujoco.MjModel:
    """``MjModel.from_xml_path(path)`` without MuJoCo's notice that Gymnasium's assets use the
    deprecated ``settotalmass`` (MuJoCo would print it and append it to ``MUJOCO_LOG.TXT`` in the
    working directory); any other warning of the compiler is raised as a Python
    ``RuntimeWarning``. The model is the same: only where the warning goes changes."""
    import warnings

    said: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(said.append)
    try:
        model = mujoco.MjModel.from_xml_path(path)
    finally:
        mujoco.set_mju_user_warning(previous)
    for text in said:
        if not text.startswith(_SHIPPED_DEPRECATIONS):
            warnings.warn(f"MuJoCo: {text}", RuntimeWarning, stacklevel=2)
    return model


def load_model(source: Any) -> mujoco.MjModel:
    """An ``MjModel`` from an MjModel, an MJCF path (or Gymnasium asset name), or a MuJoCo env."""
    if isinstance(source, mujoco.MjModel):
        return source
    if isinstance(source, (str, os.PathLike)):
        return compile_xml_path(gymnasium_asset(os.fspath(source)))
    model = getattr(getattr(source, "unwrapped", source), "model", None)
    if isinstance(model, mujoco.MjModel):
        return model
    raise ValueError(
        "expected an mujoco.MjModel, an MJCF path or a Gymnasium MuJoCo env, "
        f"got {type(source).__name__}"
    )


def _name(model: mujoco.MjModel, obj: mujoco.mjtObj, idx: int) -> str:
    return mujoco.mj_id2name(model, obj, idx) or f"#{idx}"


def _ignored(names: Sequence[str], actuators: list[str]) -> set[str]:
    if isinstance(names, str) or not all(isinstance(x, str) for x in names):
        raise ValueError(f"ignore_actuators must be a list of actuator names, got {names!r}")
    unknown = [x for x in names if x not in actuators]
    if unknown:
        raise ValueError(
            f"ignore_actuators: {unknown} name no actuator of the model; its actuators: {actuators}"
        )
    return set(names)


def _tendon_joints(model: mujoco.MjModel, t: int, act: str, a: int) -> tuple[int, ...]:
    """The joints tendon ``t`` moves: a fixed tendon's listed joints; a spatial tendon's, the
    joints on the kinematic path between the bodies of consecutive sites along it."""
    start, count = int(model.tendon_adr[t]), int(model.tendon_num[t])
    types = model.wrap_type[start : start + count]
    objs = model.wrap_objid[start : start + count]
    tname = _name(model, mujoco.mjtObj.mjOBJ_TENDON, t)
    if all(int(w) == int(mujoco.mjtWrap.mjWRAP_JOINT) for w in types):  # a fixed tendon
        joints = [int(j) for j in objs]
    else:
        sites = [int(o) for w, o in zip(types, objs) if int(w) == int(mujoco.mjtWrap.mjWRAP_SITE)]
        bodies = [int(model.site_bodyid[x]) for x in sites]
        joints = []
        for b1, b2 in itertools.pairwise(bodies):
            for b in _path_below_common_ancestor(model, b1, b2):
                first, num = int(model.body_jntadr[b]), int(model.body_jntnum[b])
                joints += [j for j in range(first, first + num) if j not in joints]
    if not joints:
        raise ValueError(
            f"actuator {act!r} (index {a}) drives tendon {tname!r}, which moves no joint (its "
            "sites are on one rigid body); name it in ignore_actuators=[...] to leave it out"
        )
    return tuple(dict.fromkeys(joints))


def _path_below_common_ancestor(model: mujoco.MjModel, b1: int, b2: int) -> list[int]:
    """The bodies on the tree path from ``b1`` to ``b2``, their common ancestor excluded (a
    body's joints join it to its parent, so these bodies' joints are the ones crossed)."""

    def up(b: int) -> list[int]:
        out = [b]
        while b != 0:
            b = int(model.body_parentid[b])
            out.append(b)
        return out

    p1, p2 = up(b1), up(b2)
    common = next(b for b in p1 if b in p2)
    return p1[: p1.index(common)] + p2[: p2.index(common)][::-1]


@dataclass(frozen=True, eq=False)
class Decomposition:
    """The agents of a robot, their joints and actuators, and the kinematic adjacency.

    All per-agent arrays have length ``n_agents`` and follow agent order (= actuator order).
    """

    agents: tuple[str, ...]
    joint_names: tuple[str, ...]
    actuator_names: tuple[str, ...]
    joint_types: tuple[str, ...]
    actuator_ids: np.ndarray  # [n] int
    joint_ids: np.ndarray  # [n] int
    qpos_adr: np.ndarray  # [n] int, address of each agent's joint in qpos
    dof_adr: np.ndarray  # [n] int, address of each agent's joint in qvel
    body_ids: np.ndarray  # [n] int, the child body each joint moves
    parent_link_ids: np.ndarray  # [n] int, the link (body) each joint hangs from
    ctrl_range: np.ndarray  # [n, 2] float64, (-inf, inf) where the actuator is not ctrllimited
    adjacency: np.ndarray  # [n, n] bool, symmetric, False on the diagonal
    # [n] tuples: the joints each agent's actuator moves (its one joint; a tendon's joints)
    agent_joints: tuple[tuple[int, ...], ...] = ()

    @property
    def n_agents(self) -> int:
        return len(self.agents)

    @classmethod
    def from_model(cls, source: Any, *, ignore_actuators: Sequence[str] = ()) -> Decomposition:
        """Decompose a model (MjModel, MJCF path, Gymnasium asset name or MuJoCo env).

        One agent per actuator that moves joints: a joint actuator moves its joint; a tendon
        actuator the joints its tendon couples (a fixed tendon: the joints it lists; a spatial
        tendon: the joints between the bodies of the sites along its path). ``general``,
        ``position`` and ``motor`` actuators alike. ``ignore_actuators``: actuators (by name)
        left out; they are never driven (their control stays 0).

        Raises:
            ValueError: the model has no actuator; an actuator moves no joint (a site or body
                transmission) and is not in ``ignore_actuators``; an actuator moves a joint
                other than a hinge or slide; two joint actuators drive the same joint.
        """
        model = load_model(source)
        act_names = [_name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in range(model.nu)]
        ignored = _ignored(ignore_actuators, act_names)
        actuators = [a for a in range(model.nu) if act_names[a] not in ignored]
        if not actuators:
            raise ValueError("the model has no actuator: there is no joint to make an agent of")
        moves: list[tuple[int, ...]] = []
        seen: dict[int, str] = {}
        for a in actuators:
            act, trn = act_names[a], int(model.actuator_trntype[a])
            if trn == int(mujoco.mjtTrn.mjTRN_JOINT):
                joints: tuple[int, ...] = (int(model.actuator_trnid[a, 0]),)
            elif trn == int(mujoco.mjtTrn.mjTRN_TENDON):
                joints = _tendon_joints(model, int(model.actuator_trnid[a, 0]), act, a)
            else:
                raise ValueError(
                    f"actuator {act!r} (index {a}) has transmission {mujoco.mjtTrn(trn).name}: "
                    "it moves no joint; an agent's actuator drives a joint or a tendon (name it "
                    "in ignore_actuators=[...] to leave it out)"
                )
            for j in joints:
                jtype = int(model.jnt_type[j])
                if jtype not in _SUPPORTED_JOINTS:
                    jname = _name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
                    raise ValueError(
                        f"actuator {act!r} (index {a}) drives {_JOINT_TYPE_NAMES[jtype]} joint "
                        f"{jname!r}; only hinge and slide joints can be agents"
                    )
            if trn == int(mujoco.mjtTrn.mjTRN_JOINT):
                j = joints[0]
                if j in seen:
                    jname = _name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
                    raise ValueError(
                        f"actuators {seen[j]!r} and {act!r} both drive joint {jname!r}; "
                        "one agent per joint needs one actuator per joint"
                    )
                seen[j] = act
            moves.append(joints)

        def link(body: int) -> int:
            # Bodies welded to their parent (no joint) belong to the parent's rigid link.
            while body != 0 and model.body_jntnum[body] == 0:
                body = int(model.body_parentid[body])
            return body

        jids = np.asarray([m[0] for m in moves], dtype=np.int64)  # each agent's first joint
        bodies = model.jnt_bodyid[jids].astype(np.int64)
        parents = np.array([link(int(model.body_parentid[b])) for b in bodies], dtype=np.int64)
        # the links each agent's joints touch: two agents are adjacent when they share one
        links = [
            {int(model.jnt_bodyid[j]) for j in m}
            | {link(int(model.body_parentid[model.jnt_bodyid[j]])) for j in m}
            for m in moves
        ]
        n = len(actuators)
        touch = np.array([[bool(links[i] & links[k]) for k in range(n)] for i in range(n)])
        np.fill_diagonal(touch, False)

        ids = np.asarray(actuators, dtype=np.int64)
        limited = model.actuator_ctrllimited[ids].astype(bool)
        ctrl = np.where(
            limited[:, None], model.actuator_ctrlrange[ids], np.array([-np.inf, np.inf])
        ).astype(np.float64)

        def target(a: int, m: tuple[int, ...]) -> str:
            if int(model.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_JOINT):
                return _name(model, mujoco.mjtObj.mjOBJ_JOINT, m[0])
            return _name(model, mujoco.mjtObj.mjOBJ_TENDON, int(model.actuator_trnid[a, 0]))

        return cls(
            agents=tuple(f"joint_{i}" for i in range(n)),
            joint_names=tuple(target(a, m) for a, m in zip(actuators, moves)),
            actuator_names=tuple(act_names[a] for a in actuators),
            joint_types=tuple(
                _JOINT_TYPE_NAMES[int(model.jnt_type[m[0]])]
                if int(model.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_JOINT)
                else "tendon"
                for a, m in zip(actuators, moves)
            ),
            actuator_ids=ids,
            joint_ids=jids,
            qpos_adr=model.jnt_qposadr[jids].astype(np.int64),
            dof_adr=model.jnt_dofadr[jids].astype(np.int64),
            body_ids=bodies,
            parent_link_ids=parents,
            ctrl_range=ctrl,
            adjacency=touch,
            agent_joints=tuple(moves),
        )

    @property
    def joints_of_agents(self) -> tuple[tuple[int, ...], ...]:
        """:attr:`agent_joints`, or one joint each for a Decomposition built without it."""
        return self.agent_joints or tuple((int(j),) for j in self.joint_ids)

    def agent_of_joint(self, joint_name: str) -> str:
        """The agent that drives MJCF joint ``joint_name``."""
        if joint_name not in self.joint_names:
            raise ValueError(
                f"joint {joint_name!r} is not driven by an agent; agent joints: {self.joint_names}"
            )
        return self.agents[self.joint_names.index(joint_name)]


# --------------------------------------------------------------------------------------------
# Observation layout: the state vector as a list of segments, each element owned by agents.
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Segment:
    """A contiguous piece of the state vector read from one ``MjData`` field.

    ``extract`` works on anything with the field as an attribute: an ``MjData`` (one robot) or
    a namespace of stacked arrays with leading batch dimensions (many robots).
    """

    field: str

    def extract(self, source: Any) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def owners(self, model: mujoco.MjModel, dec: Decomposition) -> list[tuple[str, list[int]]]:
        """Per element: (a readable name, the agent indices that own it; [] means global)."""
        raise NotImplementedError  # pragma: no cover


def _dof_owners(model: mujoco.MjModel, dec: Decomposition) -> dict[int, list[int]]:
    """dof → the agents whose actuators move its joint."""
    out: dict[int, list[int]] = {}
    for i, joints in enumerate(dec.joints_of_agents):
        for j in joints:
            out.setdefault(int(model.jnt_dofadr[j]), []).append(i)
    return out


def _joint_of_dof(model: mujoco.MjModel, dof: int) -> str:
    return _name(model, mujoco.mjtObj.mjOBJ_JOINT, int(model.dof_jntid[dof]))


@dataclass(frozen=True)
class QposSegment(Segment):
    """``qpos[skip:]`` (Gymnasium excludes the root's x or x, y positions), less the entries in
    ``exclude`` (a root whose x and y slides are not its first joints)."""

    field: str = "qpos"
    skip: int = 0
    exclude: tuple[int, ...] = ()

    def extract(self, source: Any) -> np.ndarray:
        if not self.exclude:
            return source.qpos[..., self.skip :]
        q = source.qpos
        return q[..., [k for k in range(self.skip, q.shape[-1]) if k not in self.exclude]]

    def owners(self, model: mujoco.MjModel, dec: Decomposition) -> list[tuple[str, list[int]]]:
        by_adr: dict[int, list[int]] = {}
        for i, joints in enumerate(dec.joints_of_agents):
            for j in joints:
                by_adr.setdefault(int(model.jnt_qposadr[j]), []).append(i)
        out = []
        for q in range(self.skip, model.nq):
            if q in self.exclude:
                continue
            j = int(np.searchsorted(model.jnt_qposadr, q, side="right") - 1)
            name = _name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
            offset = q - int(model.jnt_qposadr[j])
            label = f"qpos:{name}" + (f"[{offset}]" if model.jnt_type[j] < 2 else "")
            out.append((label, list(by_adr.get(q, []))))
        return out


@dataclass(frozen=True)
class QvelSegment(Segment):
    """``qvel``, optionally clipped to ``[-clip, clip]`` (Hopper and Walker2d clip at 10)."""

    field: str = "qvel"
    clip: float | None = None

    def extract(self, source: Any) -> np.ndarray:
        v = source.qvel
        return v if self.clip is None else np.clip(v, -self.clip, self.clip)

    def owners(self, model: mujoco.MjModel, dec: Decomposition) -> list[tuple[str, list[int]]]:
        by_dof = _dof_owners(model, dec)
        return [
            (f"qvel:{_joint_of_dof(model, d)}", list(by_dof.get(d, []))) for d in range(model.nv)
        ]


@dataclass(frozen=True)
class DofSegment(Segment):
    """A per-degree-of-freedom field from ``start`` on, e.g. ``qfrc_actuator[6:]``."""

    field: str = "qfrc_actuator"
    start: int = 0

    def extract(self, source: Any) -> np.ndarray:
        return getattr(source, self.field)[..., self.start :]

    def owners(self, model: mujoco.MjModel, dec: Decomposition) -> list[tuple[str, list[int]]]:
        by_dof = _dof_owners(model, dec)
        return [
            (f"{self.field}:{_joint_of_dof(model, d)}", list(by_dof.get(d, [])))
            for d in range(self.start, model.nv)
        ]


@dataclass(frozen=True)
class BodySegment(Segment):
    """A per-body field (``cinert`` 10 wide, ``cvel`` and ``cfrc_ext`` 6 wide) from body
    ``start`` on, flattened body by body, optionally clipped to ``clip=(low, high)``.

    A body's block belongs to every agent whose joint moves that body; blocks of bodies that no
    agent moves (the root, welded bodies) are global.
    """

    field: str = "cfrc_ext"
    start: int = 1
    clip: tuple[float, float] | None = None

    def extract(self, source: Any) -> np.ndarray:
        v = getattr(source, self.field)[..., self.start :, :]
        if self.clip is not None:
            v = np.clip(v, self.clip[0], self.clip[1])
        return v.reshape(*v.shape[:-2], -1)

    def owners(self, model: mujoco.MjModel, dec: Decomposition) -> list[tuple[str, list[int]]]:
        width = getattr(mujoco.MjData(model), self.field).shape[-1]
        out = []
        for b in range(self.start, model.nbody):
            agents = [
                i for i, joints in enumerate(dec.joints_of_agents)
                if any(int(model.jnt_bodyid[j]) == b for j in joints)
            ]  # fmt: skip
            bname = _name(model, mujoco.mjtObj.mjOBJ_BODY, b)
            out += [(f"{self.field}:{bname}[{k}]", agents) for k in range(width)]
        return out


def _within(adjacency: np.ndarray, i: int, k: int) -> tuple[int, ...]:
    """The agents within ``k`` hops of ``i`` (not ``i``), nearest first, then by index."""
    seen, frontier, out = {i}, [i], []
    for _ in range(k):
        if not frontier:  # every reachable agent seen: more hops add nothing
            break
        nxt = sorted({int(j) for f in frontier for j in np.flatnonzero(adjacency[f])} - seen)
        out += nxt
        seen |= set(nxt)
        frontier = nxt
    return tuple(out)


class ObservationLayout:
    """Where each agent's local state ``s_i`` and the global state ``s_g`` sit.

    Attributes:
        segments: the state vector, in order.
        state_dim: ``S``, the length of the single-robot observation.
        local_dim: ``L``, the width of every ``s_i``.
        global_dim: ``G``, the width of ``s_g``.
        local_index: ``[n, L]`` indices of each agent's ``s_i`` in the state vector.
        global_index: ``[G]`` indices of ``s_g`` in the state vector.
        obs_index: ``[n, L + G]``; agent ``i``'s observation is ``state[obs_index[i]]`` (where
            :attr:`pad_mask` has padding, of the state with a 0 appended: index ``S``).
        local_slice, global_slice: where ``s_i`` and ``s_g`` sit in an agent's observation.
        state_labels: a readable name per state element, e.g. ``"qvel:bthigh"``.
        obs_k: the observation depth (MaMuJoCo's ``agent_obsk``): ``s_i`` also holds the local
            states of the agents within ``obs_k`` hops of ``i`` in :attr:`Decomposition.adjacency`,
            nearest first (then by agent index); ``0``: its own only.
        neighbours: ``[n]`` tuples, the agents whose local states ``s_i`` holds after ``i``'s own.
        pad_mask: ``[n, L]`` bool, True where ``s_i`` is padding (0): agents with fewer
            neighbours (or, with a ``partition``, fewer joints) are padded at the end to the
            widest ``s_i``, so all widths are equal.
        partition: an :class:`~smile_marl.envs.partitions.AgentPartition`: one agent per group
            of joints, ``s_i`` its joints' local states in the group's order (``n`` = groups);
            None: one agent per joint.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        dec: Decomposition,
        segments: Sequence[Segment],
        *,
        obs_k: int = 0,
        partition: Any = None,
    ) -> None:
        if isinstance(obs_k, bool) or not isinstance(obs_k, (int, np.integer)) or obs_k < 0:
            raise ValueError(f"obs_k must be an int >= 0, got {obs_k!r}")
        if obs_k > dec.n_agents:
            raise ValueError(
                f"obs_k must be <= the robot's {dec.n_agents} agents (hops beyond that reach no "
                f"one new), got {obs_k!r}"
            )
        self.obs_k = int(obs_k)
        self.segments: tuple[Segment, ...] = tuple(segments)
        labels: list[str] = []
        owners: list[list[int]] = []
        for seg in self.segments:
            for label, agents in seg.owners(model, dec):
                labels.append(label)
                owners.append(agents)
        n = dec.n_agents
        # agents whose actuators move more joints (tendons) hold more: padded below
        local = [[k for k, o in enumerate(owners) if i in o] for i in range(n)]
        self.state_labels: tuple[str, ...] = tuple(labels)
        self.state_dim = len(labels)
        adjacency = dec.adjacency
        if partition is not None:  # an agent per group: its joints' local states, in order
            local = [[k for j in group for k in local[j]] for group in partition.groups]
            adjacency, n = partition.adjacency, partition.n_agents
        self.neighbours = tuple(_within(adjacency, i, self.obs_k) for i in range(n))
        if self.obs_k > 0:  # each agent's own elements, then its neighbours', nearest first
            local = [local[i] + [k for j in self.neighbours[i] for k in local[j]] for i in range(n)]
        width = max(len(idx) for idx in local)
        local = [idx + [self.state_dim] * (width - len(idx)) for idx in local]
        self.local_index = np.asarray(local, dtype=np.int64).reshape(n, -1)
        self.pad_mask = self.local_index == self.state_dim
        self.padded = bool(self.pad_mask.any())
        #: ``[n, A]`` bool, True at the action entries no actuator reads (a partition's smaller
        #: groups, padded at the end); all False with one actuator per agent
        self.action_pad_mask = (
            np.zeros((n, 1), dtype=bool) if partition is None else partition.pad_mask.copy()
        )
        self.global_index = np.asarray([k for k, o in enumerate(owners) if not o], dtype=np.int64)
        self.local_dim = int(self.local_index.shape[1])
        self.global_dim = len(self.global_index)
        self.obs_dim = self.local_dim + self.global_dim
        self.obs_index = np.concatenate(
            [self.local_index, np.broadcast_to(self.global_index, (n, self.global_dim))], axis=1
        )
        plain = (
            len(self.segments) == 2
            and type(self.segments[0]) is QposSegment
            and not self.segments[0].exclude  # type: ignore[attr-defined]
            and type(self.segments[1]) is QvelSegment
            and self.segments[1].clip is None
        )
        self._qpos_qvel: int | None = self.segments[0].skip if plain else None  # type: ignore[attr-defined]
        self.local_slice = slice(0, self.local_dim)
        self.global_slice = slice(self.local_dim, self.obs_dim)

    def state(self, source: Any) -> np.ndarray:
        """The single-robot observation ``[..., S]`` from an MjData or stacked fields."""
        if self._qpos_qvel is not None:  # the common case, without per-segment calls
            skip = self._qpos_qvel
            return np.concatenate((source.qpos[..., skip:], source.qvel), axis=-1)
        parts = [seg.extract(source) for seg in self.segments]
        return parts[0].copy() if len(parts) == 1 else np.concatenate(parts, axis=-1)

    def agent_observations(self, state: np.ndarray) -> np.ndarray:
        """``[..., S]`` state → ``[..., n, L + G]`` float32 agent observations."""
        if self.padded:  # index S is the padding's 0
            state = np.concatenate([state, np.zeros((*state.shape[:-1], 1))], axis=-1)
        return state[..., self.obs_index].astype(np.float32, copy=False)

    def observation_labels(self, agent_index: int) -> tuple[str, ...]:
        """A readable name per element of agent ``agent_index``'s observation."""
        labels = (*self.state_labels, "pad")
        return tuple(labels[k] for k in self.obs_index[agent_index])

    def as_dict(self) -> dict[str, Any]:
        """The layout as plain values (for env metadata and logging)."""
        return {
            "obs_k": self.obs_k,
            "local_dim": self.local_dim,
            "global_dim": self.global_dim,
            "state_dim": self.state_dim,
            "local_slice": (self.local_slice.start, self.local_slice.stop),
            "global_slice": (self.global_slice.start, self.global_slice.stop),
        }
