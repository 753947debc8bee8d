"""A study's registered analysis (its ``study.yml``: :mod:`smile_marl.study.spec`), from the
run JSONs alone.

Scores are each run's final evaluation mean, normalised per robot by
``(R − R_random) / (R_ref − R_random)``: the robot's ``random_return`` and the median of the
robot's runs of the study's ``reference`` method. Statistics are ``rliable``'s (interquartile
mean, probability of improvement) under a stratified bootstrap: each (method, robot) cell's seeds
are resampled with replacement, independently, and the statistic recomputed (``resamples``
times; percentile intervals). Strata may hold unequal numbers of seeds (the first study:
HalfCheetah 10, the others 5), which rliable's score matrices cannot, so the resampling is done
here over ragged cells, with rliable's two statistics written out vectorised over the resamples
(a test checks them against rliable's own). A cell with fewer than ``min_seeds`` seeds gets
points, no interval.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from smile_marl.study.records import read_record
from smile_marl.study.spec import Hypothesis, StudySpec

__all__ = ["Run", "Study", "holm", "load_runs", "verdict"]

MIN_SEEDS = 5  # bootstrap()'s default; a study sets its own (min_seeds)
REPS = 10_000  # likewise (resamples)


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
    min_seeds: int = MIN_SEEDS,
) -> tuple[float, float | None, float | None]:
    """``statistic(cells)`` and its 95% stratified bootstrap interval: each cell resampled with
    replacement on its own, ``reps`` times at once (``statistic`` maps cells of shape
    ``[reps, n]`` to ``[reps]``). No interval (None) when a cell has fewer than
    ``min_seeds`` seeds."""
    point = float(np.asarray(statistic({c: v[None] for c, v in cells.items()})).reshape(-1)[0])
    if any(len(v) < min_seeds for v in cells.values()):
        return point, None, None
    rng = np.random.default_rng(seed)
    resampled = {c: v[rng.integers(0, len(v), (reps, len(v)))] for c, v in cells.items()}
    lo, hi = np.percentile(statistic(resampled), [2.5, 97.5])
    return point, float(lo), float(hi)


@dataclass
class Study:
    """The runs of a study (:class:`~smile_marl.study.spec.StudySpec`), scored and normalised;
    every registered statistic is a method, every hypothesis's verdict :meth:`hypotheses`."""

    runs: list[Run]
    spec: StudySpec
    raw: dict[tuple[str, str], np.ndarray] = field(init=False)
    norm: dict[tuple[str, str], np.ndarray] = field(init=False)
    seeds: dict[tuple[str, str], list[int]] = field(init=False)

    def __post_init__(self) -> None:
        robots = self.spec.robots
        for r in self.runs:  # a run the design does not know is no score of this study
            if r.env not in robots or r.method not in self.spec.methods:
                raise ValueError(
                    f"run {r.env}__{r.method}__{r.seed}: robot {r.env!r} or method {r.method!r} "
                    f"is not in the study's design (robots {list(robots)}, methods "
                    f"{list(self.spec.methods)})"
                )
        cells: dict[tuple[str, str], list[Run]] = {}
        for r in sorted(self.runs, key=lambda r: (r.env, r.method, r.seed)):
            cells.setdefault((r.env, r.method), []).append(r)
        random = {name: robot.random_return for name, robot in robots.items()}
        clean = {
            c: np.array([x.final if math.isfinite(x.final) else random[c[0]] for x in rs])
            for c, rs in cells.items()
        }
        self.raw = clean
        self.seeds = {c: [x.seed for x in rs] for c, rs in cells.items()}
        self.norm = {}
        for (env, method), x in clean.items():
            ref = self.reference(env)
            self.norm[(env, method)] = (x - random[env]) / (ref - random[env])

    @property
    def envs(self) -> tuple[str, ...]:
        """The study's robots, in its order."""
        return tuple(self.spec.robots)

    def _bootstrap(self, cells: dict[Any, np.ndarray], statistic: Callable, **kw: Any) -> tuple:
        kw.setdefault("reps", self.spec.resamples)
        return bootstrap(cells, statistic, min_seeds=self.spec.min_seeds, **kw)

    def reference(self, env: str) -> float:
        """R_ref: the median final return of the robot's runs of the study's reference method
        (NaN without any)."""
        x = self.raw.get((env, self.spec.reference)) if hasattr(self, "raw") else None
        return float(np.median(x)) if x is not None and len(x) else math.nan

    def envs_with(self, *methods: str) -> list[str]:
        return [e for e in self.envs if all((e, m) in self.norm for m in methods)]

    def methods(self) -> list[str]:
        """The methods with a run on some robot, in the study's order."""
        return [m for m in self.spec.methods if any((e, m) in self.norm for e in self.envs)]

    # -- per robot ---------------------------------------------------------------------------
    def cell_iqm(self, env: str, method: str, *, normalised: bool = False) -> tuple:
        x = (self.norm if normalised else self.raw)[(env, method)]
        return self._bootstrap({0: x}, lambda c: iqm(c[0]))

    def _pair(self, a: str, b: str, envs: Sequence[str] | None, statistic: Any) -> tuple:
        """``statistic(cells, envs)`` over the (robot, method) cells of ``a`` and ``b`` on
        ``envs`` (default: every robot where both ran), with its bootstrap interval."""
        envs = list(envs) if envs is not None else self.envs_with(a, b)
        if not envs:
            return math.nan, None, None
        cells = {(e, m): self.norm[(e, m)] for e in envs for m in (a, b)}
        return self._bootstrap(cells, lambda c: statistic(c, envs))

    def _statistic(self, test: str, a: str, b: str) -> Callable[[dict, list[str]], np.ndarray]:
        """A pairwise test's statistic of ``(cells, envs)``, cells ``(robot, method) -> [..., n]``
        (vectorised over the leading axes): what the bootstrap resamples and the permutation
        test shuffles."""
        if test == "improvement":

            def stat(c: dict, envs: list[str]) -> np.ndarray:
                return np.mean([prob_improvement(c[(e, a)], c[(e, b)]) for e in envs], axis=0)

        elif test == "non_inferiority" and self.spec.weighting == "robots":

            def stat(c: dict, envs: list[str]) -> np.ndarray:
                return np.mean([iqm(c[(e, a)]) - iqm(c[(e, b)]) for e in envs], axis=0)

        elif test == "non_inferiority":

            def stat(c: dict, envs: list[str]) -> np.ndarray:
                pool = lambda m: np.concatenate([c[(e, m)] for e in envs], axis=-1)  # noqa: E731
                return iqm(pool(a)) - iqm(pool(b))

        elif test == "slope":

            def stat(c: dict, envs: list[str]) -> np.ndarray:
                n = np.array([self.spec.robots[e].joints for e in envs], dtype=np.float64)
                d = np.stack([iqm(c[(e, a)]) - iqm(c[(e, b)]) for e in envs], axis=-1)  # [..., r]
                dn = n - n.mean()
                if len(envs) < 2 or not (dn**2).sum():
                    return np.full(d.shape[:-1], math.nan)
                return ((d - d.mean(-1, keepdims=True)) * dn).sum(-1) / (dn**2).sum()

        else:
            raise ValueError(f"study: no pairwise statistic for a {test!r} test")
        return stat

    def improvement(self, a: str, b: str, envs: Sequence[str] | None = None) -> tuple:
        """P(a > b) averaged over ``envs`` (default: every robot where both ran)."""
        return self._pair(a, b, envs, self._statistic("improvement", a, b))

    def iqm_difference(self, a: str, b: str, envs: Sequence[str] | None = None) -> tuple:
        """IQM of ``a``'s normalised scores pooled over ``envs`` minus ``b``'s (the study's
        ``weighting: robots``: the mean over ``envs`` of each robot's IQM difference)."""
        return self._pair(a, b, envs, self._statistic("non_inferiority", a, b))

    def aggregate_iqm(self, method: str, envs: Sequence[str] | None = None) -> tuple:
        """IQM of ``method``'s normalised scores pooled over ``envs`` (default: every robot it
        ran; every run weighs the same, so a robot of 10 seeds weighs twice one of 5, as in
        rliable's pooled IQM), with its stratified bootstrap interval."""
        envs = [e for e in (envs if envs is not None else self.envs) if (e, method) in self.norm]
        if not envs:
            return math.nan, None, None
        cells = {e: self.norm[(e, method)] for e in envs}
        if self.spec.weighting == "robots":  # every robot weighs the same
            return self._bootstrap(cells, lambda c: np.mean([iqm(v) for v in c.values()], axis=0))
        return self._bootstrap(cells, lambda c: iqm(np.concatenate(list(c.values()), axis=-1)))

    def slope(self, a: str, b: str, envs: Sequence[str] | None = None) -> tuple:
        """The least-squares slope of IQM_norm(a) − IQM_norm(b) on the robots' joints (over
        ``envs``; default: every robot where both ran)."""
        envs = list(envs) if envs is not None else self.envs_with(a, b)
        if len(envs) < 2:
            return math.nan, None, None
        return self._pair(a, b, envs, self._statistic("slope", a, b))

    def permutation(
        self, h: Hypothesis, envs: Sequence[str] | None = None, *, seed: int = 0
    ) -> float:
        """The one-sided p-value of a pairwise hypothesis's statistic under its null, by a
        permutation test stratified by robot: within each robot, ``a``'s and ``b``'s normalised
        scores are pooled and relabelled at random (``permutations`` times), the statistic
        recomputed, and p = (1 + #{null ≥ observed}) / (1 + permutations). The null is "no
        difference" (the labels exchangeable on every robot; P(a > b) = 0.5, a slope of 0); for
        ``non_inferiority`` ``a``'s scores are first raised by the margin, so the null is a
        difference of −margin. NaN where the methods share no robot (``slope``: fewer than 2)."""
        a, b = h.a, h.b
        envs = list(envs) if envs is not None else self._pair_robots(h)
        if len(envs) < (2 if h.test == "slope" else 1):
            return math.nan
        stat = self._statistic(h.test, a, b)
        shift = h.margin if h.test == "non_inferiority" else 0.0
        cells = {
            (e, m): self.norm[(e, m)] + (shift if m == a else 0.0) for e in envs for m in (a, b)
        }
        observed = float(np.asarray(stat({k: v[None] for k, v in cells.items()}, envs))[0])
        if not math.isfinite(observed):
            return math.nan
        rng = np.random.default_rng(seed)
        reps = self.spec.permutations
        shuffled = {}
        for e in envs:
            x, y = cells[(e, a)], cells[(e, b)]
            pool = np.concatenate([x, y])
            order = rng.permuted(np.tile(np.arange(len(pool)), (reps, 1)), axis=1)
            shuffled[(e, a)], shuffled[(e, b)] = pool[order[:, : len(x)]], pool[order[:, len(x) :]]
        null = np.asarray(stat(shuffled, envs))
        return float((1 + np.sum(null >= observed - 1e-12)) / (1 + reps))

    def leave_one_out(self, h: Hypothesis) -> dict[str, tuple[tuple, str]]:
        """A pairwise hypothesis's statistic, interval and verdict with each of its robots left
        out in turn: ``{robot left out: ((value, lo, hi), verdict)}`` (empty with fewer robots
        than the test needs once one is out)."""
        envs = self._pair_robots(h)
        if len(envs) < (3 if h.test == "slope" else 2):
            return {}
        fn = self._pair_test(h)
        out = {}
        for e in envs:
            v = fn(h.a, h.b, [x for x in envs if x != e])
            out[e] = (v, verdict(v[1], v[2], h.bound))
        return out

    def welch(self, a: str, b: str, env: str) -> float:
        """The two-sided p-value of Welch's t-test of ``a``'s raw final returns against ``b``'s
        on ``env`` (NaN with fewer than 2 seeds in either, or no spread in both)."""
        from scipy import stats

        x, y = self.raw[(env, a)], self.raw[(env, b)]
        if len(x) < 2 or len(y) < 2:
            return math.nan
        return float(stats.ttest_ind(x, y, equal_var=False).pvalue)

    def welch_tests(self, pairs: Sequence[tuple[str, str]] | None = None) -> list[dict[str, Any]]:
        """The secondary test: Welch's t-test per robot and pair (default: the study's
        ``pairs``) on raw final returns, each p-value also Holm-corrected over the pairs
        tested on its robot. One row per robot and pair where both ran: ``env``, ``a``, ``b``,
        ``seeds`` (a, b), ``difference`` (mean a − mean b), ``p`` and ``p_holm``."""
        pairs = self.spec.pairs if pairs is None else pairs
        rows: list[dict[str, Any]] = []
        for env in self.envs:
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

    def spearman(self, a: str, b: str) -> tuple[float, float]:
        """Spearman's correlation of the point estimates IQM_norm(a, r) − IQM_norm(b, r) with
        the robots' joints, and its exact two-sided permutation p-value (every ordering of the
        robots' joints, ties kept; with 5 robots the asymptotic p-value is no guide). NaN for
        fewer than 3 robots."""
        from itertools import permutations

        from scipy import stats

        envs = self.envs_with(a, b)
        if len(envs) < 3:
            return math.nan, math.nan
        d = [float(iqm(self.norm[(e, a)]) - iqm(self.norm[(e, b)])) for e in envs]
        joints = [self.spec.robots[e].joints for e in envs]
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

    # -- the learned graphs --------------------------------------------------------------------
    def graph(
        self, env: str, method: str, *, entropy_bound: float = 0.95, mi_floor: float = 0.01
    ) -> dict[str, Any]:
        """A robot's graph diagnostics: relative row entropy and excess MI, each a mean over the
        analysable seeds with its bootstrap interval, and the verdict of a ``graph`` test."""
        runs = [r for r in self.runs if (r.env, r.method) == (env, method) and r.doi]
        ok = [r.doi for r in runs if r.doi.get("analysable")]
        rho = np.array([d["relative_row_entropy"] for d in ok])
        mi = np.array([d["excess_mi"] for d in ok])
        if not len(ok):
            return {"seeds": 0, "not_analysable": len(runs) - len(ok), "verdict": "inconclusive"}
        r_pt, r_lo, r_hi = self._bootstrap({0: rho}, lambda c: c[0].mean(-1))
        m_pt, m_lo, m_hi = self._bootstrap({0: mi}, lambda c: c[0].mean(-1))
        if r_hi is not None and r_hi < entropy_bound and m_lo is not None and m_lo > 0:
            v = "supported"
        elif (r_lo is not None and r_lo > entropy_bound) or (m_hi is not None and m_hi < mi_floor):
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
    def _robots(self, h: Hypothesis, *methods: str) -> list[str]:
        return [e for e in (h.robots or self.envs) if all((e, m) in self.norm for m in methods)]

    def _pair_robots(self, h: Hypothesis) -> list[str]:
        """The robots a pairwise hypothesis is tested on (a slope: every robot where both ran)."""
        return self.envs_with(h.a, h.b) if h.test == "slope" else self._robots(h, h.a, h.b)

    def _pair_test(self, h: Hypothesis) -> Callable[..., tuple]:
        """The pairwise hypothesis's ``(a, b, envs) -> (value, lo, hi)``."""
        return {"improvement": self.improvement, "non_inferiority": self.iqm_difference,
                "slope": self.slope}[h.test]  # fmt: skip

    def test(self, h: Hypothesis) -> dict[str, Any]:
        """One hypothesis's statistic, interval, per-robot results and verdict, by its test."""
        if h.test == "graph":
            per = {
                e: self.graph(e, h.method, entropy_bound=h.entropy_bound, mi_floor=h.mi_floor)
                for e in h.robots or ()
            }
            return {"per_env": per, "verdict": per[h.primary]["verdict"], "envs": [h.primary]}
        if h.test == "slope":
            envs = self.envs_with(h.a, h.b)
            pt, lo, hi = self.slope(h.a, h.b)
            return {
                "statistic": h.statistic,
                "value": (pt, lo, hi),
                "envs": envs,
                "secondary": {m: self.slope(m, h.b) for m in h.secondary},
                "spearman": {m: self.spearman(m, h.b) for m in (h.a, *h.secondary)},
                "verdict": verdict(lo, hi, h.bound),
            }
        envs = self._pair_robots(h)
        if not envs:
            return {"verdict": "inconclusive", "envs": []}
        fn = self._pair_test(h)
        pt, lo, hi = fn(h.a, h.b, envs)
        per = {e: fn(h.a, h.b, [e]) for e in envs}
        return {
            "statistic": h.statistic,
            "value": (pt, lo, hi),
            "envs": envs,
            "per_env": {e: (v, verdict(v[1], v[2], h.bound)) for e, v in per.items()},
            "verdict": verdict(lo, hi, h.bound),
        }

    def hypotheses(self) -> dict[str, dict[str, Any]]:
        """Every registered hypothesis's :meth:`test`, in the study's order; with the study's
        ``correction: holm``, each confirmatory one also carries ``p`` (:meth:`permutation`),
        ``p_holm`` (Holm across the confirmatory family) and ``interval_verdict`` (its
        interval's verdict alone), and its ``verdict`` is *supported* only when both agree;
        with ``leave_one_robot_out``, each pairwise one carries ``leave_one_out``."""
        spec = self.spec
        out = {name: self.test(h) for name, h in spec.hypotheses.items()}
        if spec.correction == "holm":
            family = list(spec.confirmatory)
            ps = [self.permutation(spec.hypotheses[n]) for n in family]
            for name, p, adjusted in zip(family, ps, holm(ps)):
                r = out[name]
                r["p"], r["p_holm"], r["interval_verdict"] = p, adjusted, r["verdict"]
                if r["verdict"] == "supported" and not adjusted < spec.alpha:
                    r["verdict"] = "inconclusive"
        if spec.leave_one_robot_out:
            for name, h in spec.hypotheses.items():
                if h.test != "graph":
                    out[name]["leave_one_out"] = self.leave_one_out(h)
        return out
