"""Deterministic rollouts of a trained run, recorded step by step for explanation.

:func:`record` plays ``episodes`` episodes of the PettingZoo env (episode ``k`` from
``reset(seed=seed + k)``) with the run's deterministic policy and keeps, per step ``t`` (the state
the agents acted on):

=================  ==================  =====================================================
field              shape               what
=================  ==================  =====================================================
``doi``            ``[T, n, n]``       the DoI matrix the policy used (row ``i``: agent ``i``)
``joint_pos``      ``[T, n, 3]``       each agent's joint anchor in the world (``xanchor``; the
                                      mean of its joints' for a tendon or a partition's group)
``body_pos``       ``[T, nbody, 3]``   every body's position in the world (``xpos``)
``ground``         ``[T, nbody]``      body touches the floor (a contact with a world geom)
``root_vel``       ``[T, 3]``          the root body's linear velocity in the world
``physics``        ``[T, P]``          MuJoCo's physics state (to render step ``t`` again)
``episode``        ``[T]``             episode index; ``step`` ``[T]`` the step in it
``reward``         ``[T]``             the team reward of the action taken at ``t``
=================  ==================  =====================================================
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

__all__ = ["Trace", "ground_contacts", "record"]

_PHYSICS = mujoco.mjtState.mjSTATE_PHYSICS


@dataclass
class Trace:
    env_id: str
    agents: list[str]
    joint_names: list[str]
    body_names: list[str]
    doi: np.ndarray
    joint_pos: np.ndarray
    body_pos: np.ndarray
    ground: np.ndarray
    root_vel: np.ndarray
    physics: np.ndarray
    episode: np.ndarray
    step: np.ndarray
    reward: np.ndarray
    dt: float
    returns: list[float] = field(default_factory=list)
    seeds: list[int] = field(default_factory=list)

    @property
    def n_agents(self) -> int:
        return len(self.agents)

    def __len__(self) -> int:
        return int(self.doi.shape[0])


def ground_contacts(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """``[nbody]`` bool: the body has a contact with a geom of the world body (the floor)."""
    touching = np.zeros(model.nbody, dtype=bool)
    if data.ncon:
        bodies = model.geom_bodyid[data.contact.geom[: data.ncon]]  # [ncon, 2]
        for b1, b2 in bodies:
            if b1 == 0 and b2 != 0:
                touching[b2] = True
            elif b2 == 0 and b1 != 0:
                touching[b1] = True
    return touching


def record(run: Any, *, episodes: int = 1, seed: int = 0, max_steps: int | None = None) -> Trace:
    """Roll out ``run`` (a :class:`~smile_marl.algos.trained.TrainedRun`) and record a Trace."""
    import smile_marl

    if not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes: expected an int >= 1, got {episodes!r}")
    s = run.settings
    env = smile_marl.make(s.env_id, max_cycles=s.max_cycles, **s.env_kwargs)
    model, data = env.model, env.data
    dec = env.decomposition
    # each agent's joints: its actuator's (one, or a tendon's), or its partition group's; its
    # node sits at their anchors' mean
    moves = dec.joints_of_agents
    groups = list(moves) if env.partition is None else [
        tuple(j for a in group for j in moves[a]) for group in env.partition.groups
    ]  # fmt: skip
    names = (
        list(dec.joint_names) if env.partition is None
        else ["+".join(dec.joint_names[a] for a in group) for group in env.partition.groups]
    )  # fmt: skip
    members = [list(g) for g in groups]
    size = mujoco.mj_stateSize(model, _PHYSICS)
    fields = ("doi", "joint_pos", "body_pos", "ground", "root_vel", "physics", "episode", "step")
    rows: dict[str, list[Any]] = {k: [] for k in (*fields, "reward")}
    n = len(env.possible_agents)
    returns, seeds = [], []
    vel = np.zeros(6)
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k)
        total, t = 0.0, 0
        while True:
            actions, doi = run.act(obs, env.state())
            if doi.shape != (n, n):  # a single-agent run: no graph between the joints
                doi = np.eye(n)
            state = np.empty(size)
            mujoco.mj_getState(model, data, state, _PHYSICS)
            mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, 1, vel, 0)
            rows["doi"].append(doi)
            rows["joint_pos"].append(np.stack([data.xanchor[m].mean(0) for m in members]))
            rows["body_pos"].append(data.xpos.copy())
            rows["ground"].append(ground_contacts(model, data))
            rows["root_vel"].append(vel[3:].copy())  # world-frame linear velocity
            rows["physics"].append(state)
            rows["episode"].append(k)
            rows["step"].append(t)
            obs, rewards, terms, truncs, _ = env.step(actions)
            r = float(next(iter(rewards.values())))
            rows["reward"].append(r)
            total, t = total + r, t + 1
            if any(terms.values()) or any(truncs.values()) or (max_steps and t >= max_steps):
                break
        returns.append(total)
        seeds.append(seed + k)
    body_names = [model.body(b).name for b in range(model.nbody)]
    dt = env.dt
    env.close()
    arrays = {k: np.asarray(v) for k, v in rows.items()}
    return Trace(
        env_id=s.env_id,
        agents=list(run.agents),
        joint_names=names,
        body_names=body_names,
        dt=dt,
        returns=returns,
        seeds=seeds,
        **arrays,
    )
