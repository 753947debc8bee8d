"""The study's registered analysis (docs/study/PREREGISTRATION.md), from the run JSONs alone.

Scores are each run's final evaluation mean, normalised per robot by
``(R − R_random) / (R_ppo − R_random)``: :data:`R_RANDOM` (``python -m
smile_marl.study.random_returns``, registered) and the median of the robot's ``ppo`` runs.
Statistics are ``rliable``'s (interquartile mean, probability of improvement) under a stratified
bootstrap: each (method, robot) cell's seeds are resampled with replacement, independently, and
the statistic recomputed (10,000 times; percentile intervals). The strata hold unequal numbers of
seeds (HalfCheetah 10, the others 5), which rliable's score matrices cannot, so the resampling
is done here over ragged cells, with rliable's two statistics written out vectorised over the
resamples (a test checks them against rliable's own). A cell with fewer than :data:`MIN_SEEDS`
seeds gets points, no interval.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from smile_marl.study.records import read_record

__all__ = [
    "JOINTS",
    "MIN_SEEDS",
    "R_RANDOM",
    "Run",
    "Study",
    "holm",
    "verdict",
]

R_RANDOM = {  # the uniform-random policy's mean return on seed 100's held-out episodes
    "halfcheetah": -321.43,
    "walker2d": 2.10,
    "hopper": 17.59,
    "swimmer": 0.96,
    "ant": -62.38,
}
JOINTS = {"swimmer": 2, "hopper": 3, "walker2d": 6, "halfcheetah": 6, "ant": 8}
ENVS = ("halfcheetah", "walker2d", "hopper", "swimmer", "ant")
METHODS = ("ppo", "mappo", "full_central", "attention", "apodt", "apodt_paper")
H4_ENVS = ("halfcheetah", "walker2d", "hopper", "ant")  # H4: HalfCheetah primary, then secondary
MIN_SEEDS = 5
MARGIN = 0.10  # H2's non-inferiority margin, in normalised units
ENTROPY_BOUND = 0.95  # H4: a graph whose relative row entropy is below this is not uniform
MI_FLOOR = 0.01  # H4: excess MI (bits) below which posture dependence is ruled out
REPS = 10_000


@dataclass(frozen=True)
class Run:
    env: str
    method: str
    seed: int
    final: float  # the final evaluation's mean return
    evals: tuple[tuple[int, float], ...] = ()  # (frames, mean) of every evaluation
    doi: dict[str, Any] | None = None  # H4's diagnostics (graph methods)
    update_s: float | None = None  # median seconds per update


def load_runs(out: str | Path) -> list[Run]:
    """Every ``<out>/runs/*.json``."""
    runs = []
    for path in sorted((Path(out) / "runs").glob("*.json")):
        r = read_record(path)
        evals = tuple((int(e["frames"]), float(np.mean(e["returns"]))) for e in r["evals"])
        runs.append(
            Run(
                env=r["env"],
                method=r["method"],
                seed=int(r["seed"]),
                final=float(r["final"]["mean"]),
                evals=evals,
                doi=(r.get("doi") or {}).get("evaluation"),
                update_s=(r.get("cost") or {}).get("median_update_s"),
            )
        )
    return runs


def iqm(x: np.ndarray) -> np.ndarray:
    """The interquartile mean over the last axis (rliable's ``aggregate_iqm``: scipy's 25%
    trimmed mean), vectorised over the leading (bootstrap) axes."""
    from scipy import stats

    return np.asarray(stats.trim_mean(np.asarray(x, dtype=np.float64), 0.25, axis=-1))


def prob_improvement(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """P(X > Y), ties counting half, over the last axis (rliable's
    ``probability_of_improvement`` for one task: the Mann–Whitney U over ``n·m``)."""
    x, y = np.asarray(x)[..., :, None], np.asarray(y)[..., None, :]
    return ((x > y) + 0.5 * (x == y)).mean(axis=(-2, -1))


def holm(p: Sequence[float]) -> list[float]:
    """Holm's step-down adjustment of ``p`` (NaNs are left out of the family and stay NaN):
    the k-th smallest of m p-values becomes max_{j≤k} min(1, (m − j + 1)·p_(j))."""
    finite = sorted((v, i) for i, v in enumerate(p) if math.isfinite(v))
    out = [math.nan] * len(p)
    running = 0.0
    for rank, (v, i) in enumerate(finite):
        running = max(running, min(1.0, (len(finite) - rank) * v))
        out[i] = running
    return out


def verdict(lo: float | None, hi: float | None, threshold: float) -> str:
    """``supported`` (the interval lies above ``threshold``), ``not supported`` (below it) or
    ``inconclusive`` (it holds the threshold, or there is no interval)."""
    if lo is None or hi is None or not (math.isfinite(lo) and math.isfinite(hi)):
        return "inconclusive"
    if lo > threshold:
        return "supported"
    if hi < threshold:
        return "not supported"
    return "inconclusive"


def bootstrap(
    cells: dict[Any, np.ndarray],
    statistic: Callable[[dict[Any, np.ndarray]], np.ndarray],
    *,
    reps: int = REPS,
    seed: int = 0,
) -> tuple[float, float | None, float | None]:
    """``statistic(cells)`` and its 95% stratified bootstrap interval: each cell resampled with
    replacement on its own, ``reps`` times at once (``statistic`` maps cells of shape
    ``[reps, n]`` to ``[reps]``). No interval (None) when a cell has fewer than
    :data:`MIN_SEEDS` seeds."""
    point = float(np.asarray(statistic({c: v[None] for c, v in cells.items()})).reshape(-1)[0])
    if any(len(v) < MIN_SEEDS for v in cells.values()):
        return point, None, None
    rng = np.random.default_rng(seed)
    resampled = {c: v[rng.integers(0, len(v), (reps, len(v)))] for c, v in cells.items()}
    lo, hi = np.percentile(statistic(resampled), [2.5, 97.5])
    return point, float(lo), float(hi)


@dataclass
class Study:
    """The runs, scored and normalised; every registered statistic is a method."""

    runs: list[Run]
    raw: dict[tuple[str, str], np.ndarray] = field(init=False)
    norm: dict[tuple[str, str], np.ndarray] = field(init=False)
    seeds: dict[tuple[str, str], list[int]] = field(init=False)

    def __post_init__(self) -> None:
        cells: dict[tuple[str, str], list[Run]] = {}
        for r in sorted(self.runs, key=lambda r: (r.env, r.method, r.seed)):
            cells.setdefault((r.env, r.method), []).append(r)
        clean = {
            c: np.array([x.final if math.isfinite(x.final) else R_RANDOM[c[0]] for x in rs])
            for c, rs in cells.items()
        }
        self.raw = clean
        self.seeds = {c: [x.seed for x in rs] for c, rs in cells.items()}
        self.norm = {}
        for (env, method), x in clean.items():
            ref = self.reference(env)
            self.norm[(env, method)] = (x - R_RANDOM[env]) / (ref - R_RANDOM[env])

    def reference(self, env: str) -> float:
        """R_ppo: the median final return of the robot's ``ppo`` runs (NaN without any)."""
        x = self.raw.get((env, "ppo")) if hasattr(self, "raw") else None
        return float(np.median(x)) if x is not None and len(x) else math.nan

    def envs_with(self, *methods: str) -> list[str]:
        return [e for e in ENVS if all((e, m) in self.norm for m in methods)]

    def methods(self) -> list[str]:
        """The methods with a run on some robot, in :data:`METHODS` order."""
        return [m for m in METHODS if any((e, m) in self.norm for e in ENVS)]

    # -- per robot ---------------------------------------------------------------------------
    def cell_iqm(self, env: str, method: str, *, normalised: bool = False) -> tuple:
        x = (self.norm if normalised else self.raw)[(env, method)]
        return bootstrap({0: x}, lambda c: iqm(c[0]))

    def _pair(self, a: str, b: str, envs: Sequence[str] | None, statistic: Any) -> tuple:
        """``statistic(cells, envs)`` over the (robot, method) cells of ``a`` and ``b`` on
        ``envs`` (default: every robot where both ran), with its bootstrap interval."""
        envs = list(envs) if envs is not None else self.envs_with(a, b)
        if not envs:
            return math.nan, None, None
        cells = {(e, m): self.norm[(e, m)] for e in envs for m in (a, b)}
        return bootstrap(cells, lambda c: statistic(c, envs))

    def improvement(self, a: str, b: str, envs: Sequence[str] | None = None) -> tuple:
        """P(a > b) averaged over ``envs`` (default: every robot where both ran)."""

        def stat(c: dict, envs: list[str]) -> np.ndarray:
            return np.mean([prob_improvement(c[(e, a)], c[(e, b)]) for e in envs], axis=0)

        return self._pair(a, b, envs, stat)

    def iqm_difference(self, a: str, b: str, envs: Sequence[str] | None = None) -> tuple:
        """IQM of ``a``'s normalised scores pooled over ``envs`` minus ``b``'s."""

        def stat(c: dict, envs: list[str]) -> np.ndarray:
            pool = lambda m: np.concatenate([c[(e, m)] for e in envs], axis=-1)  # noqa: E731
            return iqm(pool(a)) - iqm(pool(b))

        return self._pair(a, b, envs, stat)

    def aggregate_iqm(self, method: str, envs: Sequence[str] | None = None) -> tuple:
        """IQM of ``method``'s normalised scores pooled over ``envs`` (default: every robot it
        ran; every run weighs the same, so HalfCheetah's 10 seeds weigh twice another robot's
        5, as in rliable's pooled IQM), with its stratified bootstrap interval."""
        envs = [e for e in (envs if envs is not None else ENVS) if (e, method) in self.norm]
        if not envs:
            return math.nan, None, None
        cells = {e: self.norm[(e, method)] for e in envs}
        return bootstrap(cells, lambda c: iqm(np.concatenate(list(c.values()), axis=-1)))

    def slope(self, a: str, b: str = "ppo") -> tuple:
        """H5: the least-squares slope of IQM_norm(a) − IQM_norm(b) on the robots' joints."""
        envs = self.envs_with(a, b)
        if len(envs) < 2:
            return math.nan, None, None
        cells = {(e, m): self.norm[(e, m)] for e in envs for m in (a, b)}
        n = np.array([JOINTS[e] for e in envs], dtype=np.float64)

        def stat(c: dict) -> np.ndarray:
            d = np.stack([iqm(c[(e, a)]) - iqm(c[(e, b)]) for e in envs], axis=-1)  # [..., r]
            dn = n - n.mean()
            if len(envs) < 2 or not (dn**2).sum():
                return np.full(d.shape[:-1], math.nan)
            return ((d - d.mean(-1, keepdims=True)) * dn).sum(-1) / (dn**2).sum()

        return bootstrap(cells, stat)

    def welch(self, a: str, b: str, env: str) -> float:
        """The two-sided p-value of Welch's t-test of ``a``'s raw final returns against ``b``'s
        on ``env`` (NaN with fewer than 2 seeds in either, or no spread in both)."""
        from scipy import stats

        x, y = self.raw[(env, a)], self.raw[(env, b)]
        if len(x) < 2 or len(y) < 2:
            return math.nan
        return float(stats.ttest_ind(x, y, equal_var=False).pvalue)

    def welch_tests(self, pairs: Sequence[tuple[str, str]]) -> list[dict[str, Any]]:
        """The registered secondary test: Welch's t-test per robot and pair on raw final returns,
        each p-value also Holm-corrected over the pairs tested on its robot. One row per robot
        and pair where both ran: ``env``, ``a``, ``b``, ``seeds`` (a, b), ``difference`` (mean a
        − mean b), ``p`` and ``p_holm``."""
        rows: list[dict[str, Any]] = []
        for env in ENVS:
            here = [
                {
                    "env": env,
                    "a": a,
                    "b": b,
                    "seeds": (len(self.raw[(env, a)]), len(self.raw[(env, b)])),
                    "difference": float(self.raw[(env, a)].mean() - self.raw[(env, b)].mean()),
                    "p": self.welch(a, b, env),
                }
                for a, b in pairs
                if (env, a) in self.raw and (env, b) in self.raw
            ]
            for row, adjusted in zip(here, holm([r["p"] for r in here])):
                row["p_holm"] = adjusted
            rows += here
        return rows

    def spearman(self, a: str, b: str = "ppo") -> tuple[float, float]:
        """H5's secondary: Spearman's correlation of the point estimates IQM_norm(a, r) −
        IQM_norm(b, r) with the robots' joints, and its exact two-sided permutation p-value
        (every ordering of the robots' joints, ties kept; with 5 robots the asymptotic p-value
        is no guide). NaN for fewer than 3 robots."""
        from itertools import permutations

        from scipy import stats

        envs = self.envs_with(a, b)
        if len(envs) < 3:
            return math.nan, math.nan
        d = [float(iqm(self.norm[(e, a)]) - iqm(self.norm[(e, b)])) for e in envs]
        joints = [JOINTS[e] for e in envs]
        rho = float(stats.spearmanr(joints, d).statistic)
        if not math.isfinite(rho):
            return math.nan, math.nan
        null = [float(stats.spearmanr(q, d).statistic) for q in permutations(joints)]
        p = float(np.mean([abs(v) >= abs(rho) - 1e-12 for v in null]))
        return rho, p

    def profile(self, method: str, taus: np.ndarray) -> np.ndarray:
        """The fraction of runs with a normalised score above each τ, robots weighted equally."""
        envs = self.envs_with(method)
        return np.mean([(self.norm[(e, method)][:, None] > taus).mean(0) for e in envs], axis=0)

    # -- H4 ----------------------------------------------------------------------------------
    def graph(self, env: str, method: str = "apodt") -> dict[str, Any]:
        """H4's numbers for a robot: relative row entropy and excess MI, each a mean over the
        analysable seeds with its bootstrap interval, and the verdict."""
        runs = [r for r in self.runs if (r.env, r.method) == (env, method) and r.doi]
        ok = [r.doi for r in runs if r.doi.get("analysable")]
        rho = np.array([d["relative_row_entropy"] for d in ok])
        mi = np.array([d["excess_mi"] for d in ok])
        if not len(ok):
            return {"seeds": 0, "not_analysable": len(runs) - len(ok), "verdict": "inconclusive"}
        r_pt, r_lo, r_hi = bootstrap({0: rho}, lambda c: c[0].mean(-1))
        m_pt, m_lo, m_hi = bootstrap({0: mi}, lambda c: c[0].mean(-1))
        if r_hi is not None and r_hi < ENTROPY_BOUND and m_lo is not None and m_lo > 0:
            v = "supported"
        elif (r_lo is not None and r_lo > ENTROPY_BOUND) or (m_hi is not None and m_hi < MI_FLOOR):
            v = "not supported"
        else:
            v = "inconclusive"
        return {
            "seeds": len(ok),
            "not_analysable": len(runs) - len(ok),
            "entropy": (r_pt, r_lo, r_hi),
            "excess_mi": (m_pt, m_lo, m_hi),
            "p_values": [d["p_value"] for d in ok],
            "verdict": v,
        }

    # -- the registered hypotheses -----------------------------------------------------------
    def hypotheses(self) -> dict[str, dict[str, Any]]:
        out: dict[str, dict[str, Any]] = {}
        for h, (a, b, envs) in {
            "H1": ("apodt", "mappo", None),
            "H3": ("apodt", "full_central", ["halfcheetah", "walker2d", "hopper", "ant"]),
        }.items():
            envs = [e for e in (envs or ENVS) if (e, a) in self.norm and (e, b) in self.norm]
            if not envs:
                out[h] = {"verdict": "inconclusive", "envs": []}
                continue
            pt, lo, hi = self.improvement(a, b, envs)
            per = {e: self.improvement(a, b, [e]) for e in envs}
            out[h] = {
                "statistic": f"P({a} > {b})",
                "value": (pt, lo, hi),
                "envs": envs,
                "per_env": {e: (v, verdict(v[1], v[2], 0.5)) for e, v in per.items()},
                "verdict": verdict(lo, hi, 0.5),
            }
        envs = self.envs_with("apodt", "ppo")
        if envs:
            pt, lo, hi = self.iqm_difference("apodt", "ppo", envs)
            per = {e: self.iqm_difference("apodt", "ppo", [e]) for e in envs}
            out["H2"] = {
                "statistic": "IQM(apodt) − IQM(ppo), normalised",
                "value": (pt, lo, hi),
                "envs": envs,
                "per_env": {e: (v, verdict(v[1], v[2], -MARGIN)) for e, v in per.items()},
                "verdict": verdict(lo, hi, -MARGIN),
            }
        else:
            out["H2"] = {"verdict": "inconclusive", "envs": []}
        h4 = {e: self.graph(e) for e in H4_ENVS}
        out["H4"] = {
            "per_env": h4,
            "verdict": h4["halfcheetah"]["verdict"],
            "envs": ["halfcheetah"],
        }
        envs = self.envs_with("apodt", "ppo")
        pt, lo, hi = self.slope("apodt")
        out["H5"] = {
            "statistic": "slope of IQM_norm(apodt) − IQM_norm(ppo) on joints",
            "value": (pt, lo, hi),
            "envs": envs,
            "secondary": {"mappo": self.slope("mappo")},
            "spearman": {m: self.spearman(m) for m in ("apodt", "mappo")},
            "verdict": verdict(lo, hi, 0.0),
        }
        return {k: out[k] for k in ("H1", "H2", "H3", "H4", "H5")}
