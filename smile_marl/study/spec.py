"""A study's design and registered analysis, read from its own file: ``<study>/study.yml``.

Everything the study tool needs to know about one study lives in that file, written before the
runs (it is part of the registered commit): the robots (their env, joints, random-policy return
and seeds), the methods, the reference method that fixes the normalisation, the bootstrap, and
each hypothesis with its test and decision rule. :func:`load_study` reads it with limits (the
file is data, not code: no tag constructs an object, no alias expands) and checks every field,
so a typo is one ValueError naming the key and what was expected. The first registered study's
file is ``docs/study/study.yml``.

A hypothesis names one of :data:`TESTS`:

=================== =================================================== =====================
``test``            statistic                                            supported when its
                                                                         95% interval lies
=================== =================================================== =====================
``improvement``     P(a > b), averaged over ``robots`` (rliable)         above ``threshold``
                                                                         (default 0.5)
``non_inferiority`` IQM_norm(a) − IQM_norm(b), pooled over ``robots``    above −``margin``
``slope``           least-squares slope of IQM_norm(a) − IQM_norm(b)     above ``threshold``
                    on the robots' joints                                (default 0)
``graph``           ``method``'s relative row entropy ρ and excess MI,   ρ below
                    on the first of ``robots`` (the others reported)     ``entropy_bound`` and
                                                                         MI above 0
=================== =================================================== =====================

and *not supported* when it lies on the other side (``graph``: ρ above the bound, or MI's
interval below ``mi_floor``); *inconclusive* otherwise. ``robots`` defaults to every robot
where the methods ran.

Optional top-level keys of the analysis (their defaults are the first study's analysis):

* ``weighting``: ``runs`` (default; a pooled IQM pools every run, so a robot of 10 seeds weighs
  twice one of 5, as rliable's pooled IQM) or ``robots`` (a pooled IQM is the mean over the
  robots of each robot's IQM: every robot weighs the same). ``P(a > b)`` is a mean over the
  robots either way.
* ``correction``: ``none`` (default) or ``holm``: each hypothesis in ``confirmatory`` (default:
  every hypothesis but the ``graph`` ones) also gets a one-sided, robot-stratified permutation
  p-value (``permutations`` label shufflings, default 10,000), Holm-adjusted across them; a
  confirmatory hypothesis is then *supported* only when its interval says so **and** its
  adjusted p is below ``alpha`` (default 0.05), and *inconclusive* when only its interval does.
* ``leave_one_robot_out``: ``false`` (default) or ``true``: each hypothesis's statistic,
  interval and verdict recomputed with each of its robots left out in turn (reported; no
  verdict uses it).
* ``doi_rows_episodes``: 0 (default) or k: the export keeps, for each run of a graph method,
  every step's DoI matrix and posture of the first k episodes of its final evaluation
  (:mod:`smile_marl.study.doi_rows`, ``<study>/doi_rows/``), and its graph diagnostics are those
  of the stored rows, so ``python -m smile_marl.study doi`` recomputes them from the files.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from smile_marl.runs import safe_files as sf
from smile_marl.runs.safe_yaml import load_plain_yaml

__all__ = ["STUDY_FILE", "TESTS", "Hypothesis", "Robot", "StudySpec", "load_study", "parse_study"]

STUDY_FILE = "study.yml"
MAX_STUDY_FILE = 1024 * 1024  # bytes
TESTS = ("improvement", "non_inferiority", "slope", "graph")
WEIGHTINGS = ("runs", "robots")
CORRECTIONS = ("none", "holm")
_TEST_KEYS = {  # beyond statement, test and robots: required, then optional with defaults
    "improvement": ({"a", "b"}, {"threshold": 0.5}),
    "non_inferiority": ({"a", "b", "margin"}, {}),
    "slope": ({"a", "b"}, {"threshold": 0.0, "secondary": []}),
    "graph": ({"method"}, {"entropy_bound": 0.95, "mi_floor": 0.01}),
}


@dataclass(frozen=True)
class Robot:
    name: str
    env: str  # the registered env id
    joints: int
    random_return: float  # the uniform-random policy's mean return: normalised 0
    seeds: int  # planned seeds, from the study's first_seed
    skip: tuple[str, ...] = ()  # methods not run on this robot


@dataclass(frozen=True)
class Hypothesis:
    name: str
    statement: str
    test: str
    robots: tuple[str, ...] | None  # None: every robot where its methods ran
    a: str = ""
    b: str = ""
    method: str = ""  # graph
    threshold: float = 0.0  # improvement, slope: the verdict's threshold
    margin: float = 0.0  # non_inferiority
    secondary: tuple[str, ...] = ()  # slope: the same slope for these methods against b
    entropy_bound: float = 0.95  # graph
    mi_floor: float = 0.01  # graph

    @property
    def methods(self) -> tuple[str, ...]:
        return (self.method,) if self.test == "graph" else (self.a, self.b, *self.secondary)

    @property
    def statistic(self) -> str:
        """What the test computes, as the report and ``check`` name it."""
        if self.test == "improvement":
            return f"P({self.a} > {self.b})"
        if self.test == "non_inferiority":
            return f"IQM({self.a}) − IQM({self.b}), normalised"
        if self.test == "slope":
            return f"slope of IQM_norm({self.a}) − IQM_norm({self.b}) on joints"
        return f"relative row entropy ρ < {self.entropy_bound:g} and excess MI > 0"

    @property
    def bound(self) -> float:
        """The verdict's threshold (supported: the interval lies above it); ``graph`` tests
        have a rule of their own (``entropy_bound``, ``mi_floor``)."""
        return -self.margin if self.test == "non_inferiority" else self.threshold

    @property
    def primary(self) -> str:
        """A ``graph`` test's primary robot: the first of its robots."""
        return (self.robots or ("",))[0]


@dataclass(frozen=True)
class StudySpec:
    """One study's design and registered analysis (see the module's docstring)."""

    title: str
    frames: int  # each run's budget in frames
    first_seed: int
    robots: dict[str, Robot]  # report order
    methods: tuple[str, ...]  # report order
    graph_methods: tuple[str, ...]  # methods with a learned graph (their DoI diagnostics)
    reference: str  # normalised 1: the median final return of its runs on the robot
    min_seeds: int  # fewer seeds in a cell: points, no interval
    resamples: int  # bootstrap resamples
    hypotheses: dict[str, Hypothesis]  # report order
    pairs: tuple[
        tuple[str, str], ...
    ] = ()  # compared by Welch's t-test and in the plot of P(a > b)
    notes: dict[str, str] = field(default_factory=dict)  # per-section paragraphs of the report
    reproduction: dict[str, str] | None = None  # {runs: folder, commit: short hash}
    folder: str = "docs/study"  # where the study lives in its repository (commands name it)
    weighting: str = "runs"  # pooled IQMs: "runs" (rliable's pooling) or "robots" (equal)
    correction: str = "none"  # "holm": permutation p-values, Holm-adjusted, gate "supported"
    alpha: float = 0.05  # correction="holm": the adjusted p below which a hypothesis may pass
    confirmatory: tuple[str, ...] = ()  # the family Holm's correction runs over
    permutations: int = 10_000  # label shufflings of each permutation test
    leave_one_robot_out: bool = False  # the sensitivity check, reported
    doi_rows_episodes: int = 0  # graph methods: the final evaluation's episodes kept per step

    @property
    def planned(self) -> dict[tuple[str, str], int]:
        """``(robot, method) -> seeds`` of the registered design."""
        return {
            (r.name, m): r.seeds
            for r in self.robots.values()
            for m in self.methods
            if m not in r.skip
        }

    def seeds_of(self, robot: str) -> range:
        return range(self.first_seed, self.first_seed + self.robots[robot].seeds)


def load_study(folder: str | Path) -> StudySpec:
    """``<folder>/study.yml``, read with limits (a FIFO, a symlink or a huge file in its place is
    refused) and checked (:func:`parse_study`)."""
    path = Path(folder) / STUDY_FILE
    where = f"study file {sf.printable(str(path))!r}"
    try:
        text = sf.read_text(path, limit=MAX_STUDY_FILE)
    except FileNotFoundError:
        raise ValueError(
            f"{where}: missing; a study declares its design and hypotheses there "
            "(docs/study/study.yml is the first study's)"
        ) from None
    except OSError as err:
        raise ValueError(f"{where}: unreadable ({err})") from None
    import yaml

    try:
        data = load_plain_yaml(text, where)
    except yaml.YAMLError as err:  # a syntax error or a tag
        raise ValueError(f"{where}: not plain YAML ({type(err).__name__})") from None
    return parse_study(data, where, folder=str(folder))


# -- checking ------------------------------------------------------------------------------------
def _fail(where: str, key: str, expected: str, got: Any) -> ValueError:
    return ValueError(f"{where}: {key}: expected {expected}, got {sf.printable(repr(got))[:80]}")


def _keys(node: Any, where: str, key: str, required: set[str], optional: set[str]) -> dict:
    if not isinstance(node, dict):
        raise _fail(where, key, "a mapping", node)
    missing = sorted(required - set(node))
    if missing:
        raise ValueError(f"{where}: {key}: missing {', '.join(missing)}")
    unknown = sorted(str(k) for k in set(node) - required - optional)
    if unknown:
        import difflib

        known = sorted(required | optional)
        hint = difflib.get_close_matches(unknown[0], known, n=1)
        also = f"; did you mean {hint[0]}?" if hint else f"; expected some of {known}"
        prefix = f"{key}." if key else ""
        raise ValueError(f"{where}: {prefix}{unknown[0]}: unknown key{also}")
    return node


def _str(v: Any, where: str, key: str) -> str:
    if not isinstance(v, str) or not v.strip():
        raise _fail(where, key, "a non-empty string", v)
    return v


def _int(v: Any, where: str, key: str, low: int) -> int:
    if not isinstance(v, int) or isinstance(v, bool) or v < low:
        raise _fail(where, key, f"a whole number >= {low}", v)
    return v


def _num(v: Any, where: str, key: str) -> float:
    if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
        raise _fail(where, key, "a finite number", v)
    return float(v)


def _names(v: Any, where: str, key: str, known: tuple[str, ...] | None = None) -> tuple[str, ...]:
    if not isinstance(v, list) or not all(isinstance(x, str) and x for x in v):
        raise _fail(where, key, "a list of names", v)
    if len(set(v)) != len(v):
        raise _fail(where, key, "names without repeats", v)
    for x in v:
        _known(x, where, key, known)
    return tuple(v)


def _known(name: str, where: str, key: str, known: tuple[str, ...] | None) -> str:
    if known is not None and name not in known:
        raise ValueError(f"{where}: {key}: {name!r} is not one of {list(known)}")
    return name


def _entries(top: dict, where: str, key: str, what: str) -> list[tuple[str, Any]]:
    """``top[key]``'s (name, value) pairs: a non-empty mapping whose names are strings."""
    node = top[key]
    if not isinstance(node, dict) or not node:
        raise _fail(where, key, f"a mapping of {what}", node)
    for name in node:
        _str(name, where, f"{key}.{name}")
    return list(node.items())


def parse_study(data: Any, where: str = "study file", *, folder: str = "docs/study") -> StudySpec:
    """A study's plain data (its ``study.yml``) → :class:`StudySpec`, or one ValueError naming
    the key and what was expected. ``folder``: where the study lives, unless its ``folder`` key
    says (the report's commands name it)."""
    top = _keys(
        data,
        where,
        "",
        {"title", "frames", "robots", "methods", "reference", "hypotheses"},
        {"first_seed", "graph_methods", "min_seeds", "resamples", "pairs", "notes",
         "reproduction", "folder", "weighting", "correction", "alpha", "confirmatory",
         "permutations", "leave_one_robot_out", "doi_rows_episodes"},
    )  # fmt: skip
    methods = _names(top["methods"], where, "methods")
    if not methods:
        raise _fail(where, "methods", "at least one method", [])
    robots: dict[str, Robot] = {}
    for name, r in _entries(top, where, "robots", "robot name to its fields"):
        key = f"robots.{name}"
        if "__" in name:
            raise _fail(where, key, "a name without '__' (run dirs are <robot>__<method>__<seed>)",
                        name)  # fmt: skip
        _keys(r, where, key, {"env", "joints", "random_return", "seeds"}, {"skip"})
        robots[name] = Robot(
            name=name,
            env=_str(r["env"], where, f"{key}.env"),
            joints=_int(r["joints"], where, f"{key}.joints", 1),
            random_return=_num(r["random_return"], where, f"{key}.random_return"),
            seeds=_int(r["seeds"], where, f"{key}.seeds", 1),
            skip=_names(r.get("skip", []), where, f"{key}.skip", methods),
        )
    names = tuple(robots)
    reference = _known(_str(top["reference"], where, "reference"), where, "reference", methods)
    hyps: dict[str, Hypothesis] = {}
    for name, h in _entries(top, where, "hypotheses", "name to hypothesis"):
        key = f"hypotheses.{name}"
        if not isinstance(h, dict):
            raise _fail(where, key, "a mapping", h)
        test = h.get("test")
        if test not in TESTS:
            raise _fail(where, f"{key}.test", f"one of {list(TESTS)}", test)
        required, optional = _TEST_KEYS[test]
        _keys(h, where, key, {"statement", "test", *required}, {"robots", *optional})
        fields: dict[str, Any] = {**optional, **{k: h[k] for k in optional if k in h}}
        for k in ("a", "b", "method"):
            if k in required:
                fields[k] = _known(_str(h[k], where, f"{key}.{k}"), where, f"{key}.{k}", methods)
        for k in ("threshold", "margin", "entropy_bound", "mi_floor"):
            if k in fields or k in required:
                fields[k] = _num(h[k] if k in h else fields[k], where, f"{key}.{k}")
        if test == "improvement" and not 0 <= fields["threshold"] <= 1:
            raise _fail(where, f"{key}.threshold", "a probability in [0, 1]", fields["threshold"])
        if "margin" in fields and fields["margin"] < 0:
            raise _fail(where, f"{key}.margin", "a number >= 0", fields["margin"])
        if "secondary" in fields:
            fields["secondary"] = _names(fields["secondary"], where, f"{key}.secondary", methods)
        rs = h.get("robots")
        hyps[name] = Hypothesis(
            name=name,
            statement=_str(h["statement"], where, f"{key}.statement"),
            test=test,
            robots=None if rs is None else _names(rs, where, f"{key}.robots", names),
            **fields,
        )
        if test == "graph" and not hyps[name].robots:
            raise _fail(where, f"{key}.robots", "the robots (the first is the primary)", rs)
    pairs = []
    for k, p in enumerate(top.get("pairs", [])):
        if not isinstance(p, list) or len(p) != 2:
            raise _fail(where, f"pairs[{k}]", "a pair [a, b]", p)
        pairs.append(tuple(_names(p, where, f"pairs[{k}]", methods)))
    notes = top.get("notes", {})
    if not isinstance(notes, dict) or not all(isinstance(v, str) for v in notes.values()):
        raise _fail(where, "notes", "a mapping of section name to a paragraph", notes)
    repro = top.get("reproduction")
    if repro is not None:
        _keys(repro, where, "reproduction", {"runs", "commit"}, set())
        repro = {k: _str(repro[k], where, f"reproduction.{k}") for k in ("runs", "commit")}
    weighting = top.get("weighting", "runs")
    if weighting not in WEIGHTINGS:
        raise _fail(where, "weighting", f"one of {list(WEIGHTINGS)}", weighting)
    correction = top.get("correction", "none")
    if correction not in CORRECTIONS:
        raise _fail(where, "correction", f"one of {list(CORRECTIONS)}", correction)
    alpha = _num(top.get("alpha", 0.05), where, "alpha")
    if not 0 < alpha < 1:
        raise _fail(where, "alpha", "a probability in (0, 1)", alpha)
    testable = tuple(k for k, v in hyps.items() if v.test != "graph")
    confirmatory = _names(top.get("confirmatory", list(testable)), where, "confirmatory", testable)
    if "confirmatory" in top and correction == "none":
        raise _fail(where, "confirmatory", "no list without correction: holm", top["confirmatory"])
    loo = top.get("leave_one_robot_out", False)
    if not isinstance(loo, bool):
        raise _fail(where, "leave_one_robot_out", "true or false", loo)
    return StudySpec(
        title=_str(top["title"], where, "title"),
        frames=_int(top["frames"], where, "frames", 1),
        first_seed=_int(top.get("first_seed", 0), where, "first_seed", 0),
        robots=robots,
        methods=methods,
        graph_methods=_names(top.get("graph_methods", []), where, "graph_methods", methods),
        reference=reference,
        min_seeds=_int(top.get("min_seeds", 5), where, "min_seeds", 2),
        resamples=_int(top.get("resamples", 10_000), where, "resamples", 100),
        hypotheses=hyps,
        pairs=tuple(pairs),  # type: ignore[arg-type]
        notes=dict(notes),
        reproduction=repro,
        folder=_str(top.get("folder", folder), where, "folder").rstrip("/"),
        weighting=weighting,
        correction=correction,
        alpha=alpha,
        confirmatory=confirmatory if correction == "holm" else (),
        permutations=_int(top.get("permutations", 10_000), where, "permutations", 100),
        leave_one_robot_out=loo,
        doi_rows_episodes=_int(top.get("doi_rows_episodes", 0), where, "doi_rows_episodes", 0),
    )
