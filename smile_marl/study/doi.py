"""H4's diagnostics of a learned graph: how far from uniform, and how much it depends on posture.

On a run's final policy, rolled out by :func:`record_evaluation` on the trainer's own evaluation
path (``smile_marl.algos.evaluation``: the batched env, the run's frozen observation statistics,
env seeds ``seed + 10000 + k``; PREREGISTRATION.md, Amendment 2), recording each step's DoI matrix
and, from the sub-env's MuJoCo data, its ground contacts and root velocity:

* ``relative_row_entropy``: the mean over steps and joints of ``H(W_i·) / log n`` (1: every row
  uniform);
* the posture of each step (``smile_marl.explain.postures``: stance, flight, landing, fallen) and,
  for each joint ``i``, the joint it attends to most, ``argmax_j W_ij``;
  ``mutual_information``: ``I(posture; argmax)`` in bits, averaged over joints;
  ``null_mi``: its mean under ``shifts`` circular shifts of the posture sequence within each
  episode (both sequences keep their autocorrelation; only their alignment is broken);
  ``excess_mi`` = ``mutual_information − null_mi``, and ``p_value`` = (1 + #shifts with MI ≥ the
  observed) / (1 + shifts).

The rollout's returns must agree with the run's final evaluation to ``rtol`` (they are the same
computation, so they agree exactly unless the checkpoint is not the evaluated policy or the
versions differ); otherwise ``analysable`` is false and nothing else is kept.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "EvaluationSteps",
    "diagnostics_of_rows",
    "excess_mutual_information",
    "graph_diagnostics",
    "mutual_information",
    "record_evaluation",
    "rederive",
]


def mutual_information(x: np.ndarray, y: np.ndarray) -> float:
    """``I(x; y)`` in bits of two label sequences of equal length (plug-in estimate)."""
    x, y = np.asarray(x), np.asarray(y)
    if x.shape != y.shape or x.ndim != 1 or x.size == 0:
        raise ValueError(
            f"expected two non-empty 1-d sequences of equal length, got {x.shape}, {y.shape}"
        )
    _, xi = np.unique(x, return_inverse=True)
    _, yi = np.unique(y, return_inverse=True)
    joint = np.zeros((xi.max() + 1, yi.max() + 1))
    np.add.at(joint, (xi, yi), 1.0)
    joint /= joint.sum()
    px, py = joint.sum(1, keepdims=True), joint.sum(0, keepdims=True)
    nz = joint > 0
    return float((joint[nz] * np.log2(joint[nz] / (px @ py)[nz])).sum())


def excess_mutual_information(
    labels: np.ndarray,
    targets: np.ndarray,
    episode: np.ndarray,
    *,
    shifts: int = 200,
    seed: int = 0,
) -> dict[str, float]:
    """MI between ``labels`` ``[T]`` and each column of ``targets`` ``[T, n]`` (averaged over the
    columns) against circular shifts of ``labels`` within each ``episode`` ``[T]``."""
    labels, targets, episode = np.asarray(labels), np.asarray(targets), np.asarray(episode)
    if targets.ndim == 1:
        targets = targets[:, None]

    def mi(lab: np.ndarray) -> float:
        return float(
            np.mean([mutual_information(lab, targets[:, i]) for i in range(targets.shape[1])])
        )

    observed = mi(labels)
    rng = np.random.default_rng(seed)
    bounds = [np.flatnonzero(episode == e) for e in np.unique(episode)]
    null = np.empty(shifts)
    for s in range(shifts):
        shifted = labels.copy()
        for idx in bounds:
            if len(idx) > 1:
                shifted[idx] = np.roll(labels[idx], int(rng.integers(1, len(idx))))
        null[s] = mi(shifted)
    return {
        "mutual_information": observed,
        "null_mi": float(null.mean()),
        "excess_mi": observed - float(null.mean()),
        "p_value": float((1 + (null >= observed).sum()) / (1 + shifts)),
    }


def diagnostics_of_rows(
    doi: np.ndarray, posture: np.ndarray, episode: np.ndarray, *, seed: int
) -> dict[str, Any]:
    """The graph's diagnostics of these steps (:mod:`smile_marl.study.doi`): ``steps``,
    ``relative_row_entropy``, ``postures`` (counts) and the excess MI of the posture with each
    joint's most attended joint, against ``seed``'s circular shifts."""
    doi = np.asarray(doi)
    if doi.dtype == np.float16:  # stored rows: computed on in double precision
        doi = doi.astype(np.float64)
    n = doi.shape[1]
    rows = np.clip(doi, 1e-12, None)
    rows = rows / rows.sum(-1, keepdims=True)
    entropy = -(rows * np.log(rows)).sum(-1)  # [T, n]
    counts = {str(k): int(v) for k, v in zip(*np.unique(posture, return_counts=True))}
    out: dict[str, Any] = {
        "steps": len(episode),
        "relative_row_entropy": float(entropy.mean() / np.log(n)),
        "postures": counts,
    }
    out.update(excess_mutual_information(posture, doi.argmax(-1), episode, seed=seed))
    return out


@dataclass
class EvaluationSteps:
    """The steps of an evaluation's first episodes, sub-env by sub-env (episode ``k``: sub-env
    ``k``): ``doi`` ``[T, n, n]``, ``ground`` ``[T, nbody]`` bool (body touches the floor),
    ``root_vel`` ``[T, 3]`` (the root body's world linear velocity), ``episode`` ``[T]``; and the
    episodes' ``returns``. Each step is the state the agents acted on."""

    doi: np.ndarray
    ground: np.ndarray
    root_vel: np.ndarray
    episode: np.ndarray
    returns: list[float]
    robot: str  # the robot's name (``"HalfCheetah"``), for the posture rules


def record_evaluation(run_dir: str | Path, *, episodes: int, seed: int) -> EvaluationSteps:
    """Evaluate the final policy of the run in ``run_dir`` as its trainer did (``episodes``
    sub-envs, env seeds ``seed + k``: a run's own are ``run seed + 10000 + k``) and record every
    step of each sub-env's first episode (:class:`EvaluationSteps`)."""
    import mujoco

    from smile_marl.algos.build import base_env
    from smile_marl.algos.evaluation import deterministic_returns, evaluation_env
    from smile_marl.algos.trained import load_trained
    from smile_marl.explain.trace import ground_contacts

    run = load_trained(run_dir)
    env = evaluation_env(run.settings, episodes=episodes, seed=seed, transform=run.normalizer)
    engine = base_env(env).engine
    model = engine.model
    data, vel = mujoco.MjData(model), np.zeros(6)
    n = len(run.agents)
    rows: dict[str, list[Any]] = {"doi": [], "ground": [], "root_vel": [], "episode": []}
    key = (run.group, "doi")

    def on_step(td: Any, pending: list[int]) -> None:
        doi = td.get(key).numpy() if key in td.keys(True) else None
        for k in pending:
            engine.get_data(k, data)
            mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, 1, vel, 0)
            rows["doi"].append(np.eye(n) if doi is None or doi.shape[-1] != n else doi[k])
            rows["ground"].append(ground_contacts(model, data))
            rows["root_vel"].append(vel[3:].copy())
            rows["episode"].append(k)

    returns = deterministic_returns(
        run.policy, env, max_cycles=run.settings.max_cycles, on_step=on_step
    )
    env.close()
    order = np.argsort(np.asarray(rows["episode"]), kind="stable")  # episode by episode
    arrays = {k: np.asarray(v)[order] for k, v in rows.items()}
    return EvaluationSteps(returns=list(returns), robot=engine.robot.name, **arrays)


def graph_diagnostics(
    run_dir: str | Path,
    *,
    final_returns: list[float],
    seed: int,
    rtol: float = 1e-4,
    keep_episodes: int = 0,
) -> dict[str, Any]:
    """H4's diagnostics of the run in ``run_dir`` (module docstring); ``final_returns``: its
    final evaluation's per-episode returns, on env seeds ``seed + 10000 + k``.

    ``keep_episodes`` > 0: the diagnostics are those of the first ``keep_episodes`` episodes'
    steps, their DoI rounded to float16 (:func:`smile_marl.study.doi_rows.rows_of`), which are
    returned too under ``"rows"`` (a :class:`~smile_marl.study.doi_rows.DoIRows`, for the
    caller to write beside the run's JSON), so that they re-derive from the stored rows alone."""
    from smile_marl.algos.evaluation import EVAL_SEED_OFFSET
    from smile_marl.explain.postures import segment
    from smile_marl.study.doi_rows import rows_of

    steps = record_evaluation(run_dir, episodes=len(final_returns), seed=seed + EVAL_SEED_OFFSET)
    got, want = np.asarray(steps.returns), np.asarray(final_returns, dtype=np.float64)
    worst = float(np.max(np.abs(got - want) / np.maximum(1.0, np.abs(want))))
    if not worst <= rtol:
        return {"analysable": False, "returns_max_rel_diff": worst}
    labels = segment(steps, steps.robot).astype(str)
    out: dict[str, Any] = {"analysable": True, "returns_max_rel_diff": worst}
    doi, episode = steps.doi, steps.episode
    if keep_episodes > 0:  # the diagnostics of exactly the rows kept
        out["rows"] = rows = rows_of(doi, labels, episode, episodes=keep_episodes)
        doi, labels, episode = rows.doi, rows.posture, rows.episode
    out.update(diagnostics_of_rows(doi, labels, episode, seed=seed))
    return out


RECOMPUTED = ("steps", "relative_row_entropy", "postures", "mutual_information", "null_mi",
              "excess_mi", "p_value")  # fmt: skip


def rederive(out: str | Path) -> list[tuple[str, bool, str]]:
    """For every run JSON of the study in ``out`` whose graph diagnostics came from stored rows:
    the diagnostics recomputed from ``<out>/doi_rows/`` alone against the JSON's, ``(run, same,
    what differs or the numbers)``."""
    from smile_marl.runs import safe_files as sf
    from smile_marl.study.doi_rows import read_rows
    from smile_marl.study.records import read_record

    out = Path(out)
    found = []
    for path in sorted((out / "runs").glob("*.json")):
        r = read_record(path)
        ev = (r.get("doi") or {}).get("evaluation") or {}
        ref = ev.get("rows")
        if not isinstance(ref, dict) or not isinstance(ref.get("file"), str):
            continue
        name = path.stem
        if ref["file"] != f"doi_rows/{name}":
            raise ValueError(f"run file {str(path)!r}: doi.evaluation.rows.file is not its own")
        rows = read_rows(out / ref["file"])
        if ref.get("sha256") != json.loads(sf.read_text(out / f"{ref['file']}.json"))["sha256"]:
            found.append((name, False, "its rows' SHA-256 is not the one its JSON names"))
            continue
        got = diagnostics_of_rows(rows.doi, rows.posture, rows.episode, seed=int(r["seed"]))
        diff = [k for k in RECOMPUTED if got.get(k) != ev.get(k)]
        detail = (
            f"ρ {got['relative_row_entropy']:.4f}, excess MI {got['excess_mi']:.4f} bits "
            f"(p {got['p_value']:.3f}), {got['steps']} steps of {ref.get('episodes')} episodes"
        )
        found.append((name, not diff, "differs in " + ", ".join(diff) if diff else detail))
    return found
