"""The comparison grid: method × robot × seed runs of ``smile-train``, resumable and parallel.

A grid is a YAML file (``configs/grid/paper.yml``)::

    root: runs/grid            # one run dir per run: <root>/<env>__<method>__<seed>
    frames: 1000000            # total_frames of every run
    envs: [halfcheetah, hopper]
    methods: [ppo, apodt]      # names from the methods file (configs/grid/methods.yml)
    seeds: [0, 1, 2]
    extra_seeds: {halfcheetah: {apodt: [3, 4]}}
    method_frames: {ddpg: 300000}   # a smaller budget for a method, stated in the results
    method_envs: {ppo_lr1e-2: [halfcheetah]}  # a method on these robots only
    results: docs/results      # published results: runs finished there count as done
    results_table: final_returns.csv   # the table in it (env, method, seed, frames, return)

and a method is a list of ``smile-train`` overrides (plus optional per-robot overrides) in the
methods file. :func:`plan` lists the runs with their state: ``done`` (``eval.json`` written for
the grid's frames), ``published`` (no run dir, but the grid's ``results`` folder, where
``smile-grid report`` writes, holds the run's final return at the grid's frames: a fresh checkout
goes on with what is left instead of rerunning what is committed), ``partial`` (a checkpoint:
resumed with ``resume=true``) or ``new``; a run dir the grid did not finish and cannot resume is
left alone and reported: ``other budget``, ``other config``, ``no checkpoint`` (run files but no
checkpoint) or ``unreadable``.
:func:`run_grid` runs what is not done, ``jobs`` at a time, each a ``smile-train`` process with
its output in ``<root>/<name>.log``; an interrupted grid (Ctrl-C, a killed machine) loses at most
the iterations since each run's last checkpoint, and the next ``run_grid`` resumes it. Before it
starts a run the grid takes the run dir's lock (:mod:`smile_marl.runs.run_dir`) and hands it to
the trainer, so a run another live process holds is skipped (``running elsewhere``) and two grids
on one root never run one run twice. Each trainer dies with its grid (a parent-death signal), so
a grid killed by SIGKILL leaves no orphan writing its run dir.

A running grid announces itself in ``<root>/.runner.<host>.<pid>`` with a heartbeat
(:mod:`smile_marl.experiments.runners`); :func:`request_stop` (``smile-grid stop``) asks the
grids running there, on every host, to start no new run and to exit when their running runs end,
or (``now=True``) to stop those too at once (as SIGTERM does; they resume from their last
checkpoint next time). A grid stops the same way on SIGTERM as on Ctrl-C.
"""

from __future__ import annotations

import functools
import json
import os
import signal
import stat
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "Grid",
    "RunSpec",
    "live_runners",
    "load_grid",
    "load_methods",
    "plan",
    "request_stop",
    "run_grid",
    "start_run",
]

from smile_marl import runs as rd
from smile_marl.algos.config import CONFIG_DIR
from smile_marl.cpus import available_cpus
from smile_marl.experiments.names import check_name
from smile_marl.experiments.runners import Announcement, live_runners, request_stop
from smile_marl.runs import safe_files as sf
from smile_marl.runs.lease import LEASE_LOST_EXIT, release_token
from smile_marl.runs.legacy import COMMAND, legacy_reason, upgrade_config
from smile_marl.runs.processes import python_command

DEFAULT_METHODS = CONFIG_DIR / "grid" / "methods.yml"
DEFAULT_GRID = CONFIG_DIR / "grid" / "paper.yml"


@dataclass(frozen=True)
class RunSpec:
    env: str
    method: str
    seed: int
    frames: int
    overrides: tuple[str, ...]
    run_dir: Path
    published_frames: int | None = None  # frames of the run's row in the published results

    @property
    def name(self) -> str:
        return self.run_dir.name

    def holder(self) -> str | None:
        """Who holds the run dir's lock now (a live trainer or grid), or None."""
        return rd.holder(self.run_dir)

    def running_elsewhere(self) -> bool:
        """Another live process (a trainer, another grid) holds this run dir."""
        return self.holder() is not None

    def frames_logged(self) -> int | None:
        """The frames of the last row of the run dir's ``metrics.csv`` (None: none yet)."""
        try:
            with sf.open_dir(self.run_dir) as d:
                fd = d.open_fd("metrics.csv")
            with os.fdopen(fd, "rb") as f:
                header = f.readline(4096).decode().strip().split(",")
                f.seek(0, os.SEEK_END)
                f.seek(max(0, f.tell() - 4096))
                lines = f.read(4096).decode(errors="replace").strip().splitlines()
            last = lines[-1].split(",")
            return int(float(last[header.index("frames")])) if len(lines) > 1 else None
        except (OSError, ValueError, IndexError, OverflowError):
            return None

    def unsafe(self) -> str | None:
        """Why the run dir is not a folder of the root's own (a symlink, a file), or None."""
        try:
            st = os.lstat(self.run_dir)
        except FileNotFoundError:
            return None
        except OSError as err:
            return f"its run dir cannot be examined ({err.strerror})"
        if stat.S_ISLNK(st.st_mode):
            return "its run dir is a symbolic link (never followed)"
        if not stat.S_ISDIR(st.st_mode):
            return "its run dir is not a folder"
        return None

    def state(self) -> str:
        """``done``, ``published``, ``partial``, ``new``, or why the run dir is left alone:
        ``other budget`` (a run started with another ``total_frames``: never resumed to this
        budget), ``other config`` (settings that differ from what the methods file asks for now;
        see :meth:`config_changes`), ``no checkpoint`` (run files but nothing to resume from) or
        ``unreadable`` (its ``eval.json`` or ``config.yaml`` cannot be read, or the run dir is
        not a folder of its own: a symlink is never followed) or ``smile_marl 0.1`` (a partial
        run written by 0.1: ``smile-upgrade`` it first)."""
        if self.unsafe() is not None:
            return "unreadable"
        ev = self.run_dir / "eval.json"
        if sf.lexists(ev):
            try:
                frames = json.loads(sf.read_text(ev, limit=1 << 20))["frames"]
                if not isinstance(frames, int) or isinstance(frames, bool):
                    raise ValueError(frames)
            except (OSError, ValueError, KeyError, TypeError, RecursionError):
                return "unreadable"
            if frames >= self.frames:
                if sf.lexists(self.run_dir / "config.yaml") and _saved_config(self.run_dir) is None:
                    return "unreadable"
                return "other config" if self.config_changes() else "done"
            if not sf.lexists(self.run_dir / "checkpoint.pt"):
                return "other budget"  # a finished run of a smaller budget
        if sf.lexists(self.run_dir / "checkpoint.pt"):
            if sf.lexists(self.run_dir / "config.yaml") and _saved_config(self.run_dir) is None:
                return "unreadable"  # (a checkpoint alone carries its config: a resume checks it)
            if self._saved_frames() not in (None, self.frames):
                return "other budget"
            saved = _saved_config(self.run_dir)
            if saved is not None and legacy_reason(saved) is not None:
                return "smile_marl 0.1"  # a resume would refuse it until it is upgraded
            return "other config" if self.config_changes() else "partial"
        if rd.run_files(self.run_dir):
            return "no checkpoint"
        if self.published_frames is not None and self.published_frames >= self.frames:
            return "published"
        return "new"

    @property
    def finished(self) -> bool:
        return self.state() in ("done", "published")

    def config_changes(self) -> dict[str, tuple[Any, Any]]:
        """:func:`config_changes` of this run's dir against its env, seed and overrides."""
        return config_changes(self.run_dir, self.env, self.seed, self.overrides)

    def _saved_frames(self) -> int | None:
        return (_saved_config(self.run_dir) or {}).get("total_frames")

    def command(self, *, resume: bool, threads: int | None = None) -> list[str]:
        return [
            *python_command("smile_marl.algos.train"),  # never a smile_marl/ of the cwd
            f"env={self.env}",
            *self.overrides,
            f"seed={self.seed}",
            f"total_frames={self.frames}",
            f"run_dir={self.run_dir}",
            f"resume={'true' if resume else 'false'}",
            "logger=csv",
            "progress=false",
            *([f"threads={threads}"] if threads else []),
        ]


_COMPARED = ("env", "doi", "algo")  # the sections of a run's config that define the run


def method_overrides(spec: dict[str, Any], env: str) -> tuple[str, ...]:
    """A methods-file entry's ``smile-train`` overrides on ``env``: its own, then ``per_env``'s."""
    return (*spec["overrides"], *spec["per_env"].get(env, []))


def _saved_config(run_dir: Path) -> dict[str, Any] | None:
    """The run dir's resolved ``config.yaml`` as plain data (None: missing or unreadable)."""
    try:
        return rd.read_config(run_dir / "config.yaml", sections=False)
    except ValueError:
        return None


def config_changes(
    run_dir: Path, env: str, seed: int, overrides: tuple[str, ...]
) -> dict[str, tuple[Any, Any]]:
    """``{key: (saved, wanted)}`` for each setting of ``env``, ``doi``, ``algo`` and ``seed``
    where ``run_dir``'s ``config.yaml`` differs from what ``smile-train env=<env> <overrides>
    seed=<seed>`` composes to now (a methods file edited since the run, or a changed default).
    Keys only one side has (settings added to smile-train since the run) are not compared; no
    readable ``config.yaml``: nothing to compare."""
    saved = _saved_config(run_dir)
    if saved is None:
        return {}
    if legacy_reason(saved) is not None:  # a finished 0.1 run: compared as 0.2 reads it
        saved = upgrade_config(saved)
    have = _flatten({k: saved.get(k, {}) for k in _COMPARED})
    want = _composed(env, tuple(overrides))
    changes = {k: (have[k], want[k]) for k in sorted(want.keys() & have.keys())}
    changes = {k: v for k, v in changes.items() if v[0] != v[1]}
    if "seed" in saved and saved["seed"] != seed:
        changes["seed"] = (saved["seed"], seed)
    return changes


def _flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def describe_changes(changes: dict[str, tuple[Any, Any]]) -> str:
    """:meth:`RunSpec.config_changes` in words."""
    return ", ".join(f"{k}: {a!r} there, {b!r} asked" for k, (a, b) in changes.items())


@functools.lru_cache(maxsize=512)
def _composed(env: str, overrides: tuple[str, ...]) -> dict[str, Any]:
    """The ``env``, ``doi`` and ``algo`` settings that ``smile-train env=<env> <overrides>``
    runs with, flattened to dotted keys."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
        cfg = compose("config", overrides=[f"env={env}", *overrides])
    return _flatten({k: OmegaConf.to_container(cfg[k], resolve=True) for k in _COMPARED})


@dataclass
class Grid:
    root: Path
    frames: int
    envs: list[str]
    methods: list[str]
    seeds: list[int]
    extra_seeds: dict[str, dict[str, list[int]]] = field(default_factory=dict)
    method_frames: dict[str, int] = field(default_factory=dict)
    method_envs: dict[str, list[str]] = field(default_factory=dict)  # a method on some robots only
    results: Path | None = None  # published results (smile-grid report's --out)
    results_table: str = "final_returns.csv"  # the table of finished runs in ``results``


def _load_yaml(path: Path, what: str) -> Any:
    """A grid or methods file as plain data (``yaml.safe_load``); a ValueError naming it."""
    import yaml

    if not path.is_file():
        raise ValueError(f"{what} {str(path)!r}: no such file")
    try:
        return yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(err, "problem", None) or "syntax error"
        raise ValueError(f"{what} {str(path)!r}: not valid YAML{at} ({problem})") from None
    except (OSError, UnicodeDecodeError) as err:
        raise ValueError(f"{what} {str(path)!r}: unreadable ({err})") from None


# A method's name becomes part of a folder name: letters, digits, '_', '.', '-', no '__' (the
# separator of <env>__<method>__<seed>), never '.' or '..' or a path.
def _str_list(raw: Any, where: str, key: str) -> list[str]:
    if not isinstance(raw, list) or not all(isinstance(v, str) for v in raw):
        raise ValueError(f"{where}: {key} must be a list of strings, got {raw!r}")
    return list(raw)


def load_methods(path: str | Path = DEFAULT_METHODS) -> dict[str, dict[str, Any]]:
    """The methods file: ``{name: {"overrides": [...], "per_env": {env: [...]}}}``."""
    where = f"methods file {str(path)!r}"
    raw = _load_yaml(Path(path), "methods file")
    if not isinstance(raw, dict) or not raw:
        raise ValueError(f"{where}: expected a mapping of method names")
    methods = {}
    for key, spec in raw.items():
        name = check_name(key, f"{where}: method")
        if not isinstance(spec, dict):
            raise ValueError(f"{where}: method {name!r} needs 'overrides: [key=value, …]'")
        overrides = _str_list(spec.get("overrides", []), where, f"method {name!r}: overrides")
        per_env = spec.get("per_env") or {}
        if not isinstance(per_env, dict):
            raise ValueError(f"{where}: method {name!r}: per_env must map env -> overrides")
        per_env = {
            str(e): _str_list(o, where, f"method {name!r}: per_env.{e}") for e, o in per_env.items()
        }
        methods[name] = {"overrides": overrides, "per_env": per_env}
    return methods


def _int(value: Any, where: str, minimum: int = 0) -> int:
    if not isinstance(value, int) or isinstance(value, bool) or value < minimum:
        raise ValueError(f"{where}: expected an int >= {minimum}, got {value!r}")
    return value


def _list(value: Any, where: str, key: str) -> list[Any]:
    if not isinstance(value, list) or not value:
        raise ValueError(f"{where}: {key} must be a non-empty list, got {value!r}")
    return value


def load_grid(path: str | Path = DEFAULT_GRID, **changes: Any) -> Grid:
    """Read a grid file; ``changes`` (``envs=``, ``methods=``, ``seeds=``, ``frames=``, ``root=``,
    ``results=``) replace its entries (the command line's options)."""
    where = f"grid file {str(path)!r}"
    raw = _load_yaml(Path(path), "grid file")
    if not isinstance(raw, dict):
        raise ValueError(f"{where}: expected a mapping (root, frames, envs, methods, seeds)")
    raw.update({k: v for k, v in changes.items() if v is not None})
    for key in ("root", "frames", "envs", "methods", "seeds"):
        if key not in raw:
            raise ValueError(f"{where}: missing {key!r}")
    frames = _int(raw["frames"], "grid frames", minimum=1)
    extra = raw.get("extra_seeds") or {}
    if not isinstance(extra, dict) or not all(
        isinstance(per, dict) and all(isinstance(v, list) for v in per.values())
        for per in extra.values()
    ):
        raise ValueError(f"{where}: extra_seeds must map env -> method -> [seed, …]")
    method_frames = raw.get("method_frames") or {}
    if not isinstance(method_frames, dict):
        raise ValueError(f"{where}: method_frames must map method -> frames")
    return Grid(
        root=Path(str(raw["root"])),
        frames=frames,
        envs=[check_name(e, f"{where}: env") for e in _list(raw["envs"], where, "envs")],
        methods=[
            check_name(m, f"{where}: method") for m in _list(raw["methods"], where, "methods")
        ],
        seeds=[_int(v, f"{where}: seed") for v in _list(raw["seeds"], where, "seeds")],
        extra_seeds={
            str(e): {str(m): [_int(v, f"{where}: extra seed") for v in ss] for m, ss in per.items()}
            for e, per in extra.items()
        },
        method_frames={
            str(k): _int(v, f"{where}: method_frames.{k}", minimum=1)
            for k, v in method_frames.items()
        },
        method_envs=_method_envs(raw.get("method_envs") or {}),
        results=Path(str(raw["results"])) if raw.get("results") else None,
        results_table=_table_name(raw.get("results_table", "final_returns.csv"), where),
    )


def _table_name(name: Any, where: str) -> str:
    if not isinstance(name, str) or not name.endswith(".csv") or "/" in name or ".." in name:
        raise ValueError(f"{where}: results_table must be a file name ending in .csv, got {name!r}")
    return name


def _method_envs(raw: Any) -> dict[str, list[str]]:
    if not isinstance(raw, dict) or not all(isinstance(v, list) for v in raw.values()):
        raise ValueError(f"grid method_envs: expected {{method: [env, …]}}, got {raw!r}")
    return {str(m): [str(e) for e in envs] for m, envs in raw.items()}


def published_frames(results: Path | None, table: str = "final_returns.csv") -> dict[str, int]:
    """``{run name: frames}`` of the rows of ``<results>/<table>`` (none: empty)."""
    if results is None:
        return {}
    from smile_marl.experiments.report import published_rows  # the table only, no curves

    return {
        f"{r['env']}__{r['method']}__{r['seed']}": int(r["frames"])
        for r in published_rows(results, table=table)
    }


def plan(grid: Grid, methods: dict[str, dict[str, Any]]) -> list[RunSpec]:
    """Every run of ``grid``, seed by seed (all methods' seed 0 first), in a fixed order."""
    envs_known = sorted(p.stem for p in (CONFIG_DIR / "env").glob("*.yaml"))
    for env in grid.envs:
        if env not in envs_known:
            raise ValueError(f"grid envs: unknown env {env!r}; expected one of {envs_known}")
    for m in grid.methods:
        if m not in methods:
            raise ValueError(
                f"grid methods: unknown method {m!r}; expected one of {sorted(methods)}"
            )
    for m, envs in grid.method_envs.items():
        unknown = [e for e in envs if e not in envs_known]
        if unknown:
            raise ValueError(
                f"grid method_envs: method {m!r}: unknown env(s) {unknown}; expected some of "
                f"{envs_known}"
            )
    published = published_frames(grid.results, grid.results_table)
    seeds = sorted(
        set(grid.seeds)
        | {s for per in grid.extra_seeds.values() for ss in per.values() for s in ss}
    )
    runs = []
    for seed in seeds:
        for method in grid.methods:
            for env in grid.envs:
                wanted = set(grid.seeds) | set(grid.extra_seeds.get(env, {}).get(method, []))
                if seed not in wanted or env not in grid.method_envs.get(method, [env]):
                    continue
                overrides = method_overrides(methods[method], env)
                name = f"{env}__{method}__{seed}"
                run_path = grid.root / name
                if run_path.parent != grid.root or name in (".", ".."):  # (names are checked)
                    raise ValueError(f"grid run {name!r}: its run dir leaves the root {grid.root}")
                runs.append(
                    RunSpec(
                        env=env,
                        method=method,
                        seed=seed,
                        frames=grid.method_frames.get(method, grid.frames),
                        overrides=overrides,
                        run_dir=run_path,
                        published_frames=published.get(name),
                    )
                )
    return runs


LEFT_ALONE = ("other budget", "other config", "no checkpoint", "unreadable", "smile_marl 0.1")


def _why_left_alone(spec: RunSpec, state: str) -> str:
    if state == "other budget":
        return f"its run dir holds a run with total_frames={spec._saved_frames()}"
    if state == "other config":
        changes = describe_changes(spec.config_changes())
        return f"its run dir holds a run with other settings: {changes}"
    if state == "no checkpoint":
        return f"its run dir holds {', '.join(rd.run_files(spec.run_dir))} but no checkpoint"
    if state == "smile_marl 0.1":
        return f"a partial run of smile_marl 0.1: resume it after {COMMAND} {spec.run_dir}"
    return spec.unsafe() or "its eval.json or config.yaml cannot be read"


def _parent_death_signal() -> Any:
    """A ``preexec_fn`` that has the child receive SIGTERM when this process dies (Linux's
    ``PR_SET_PDEATHSIG``), or None where there is no such thing."""
    if not sys.platform.startswith("linux"):
        return None
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)
    parent = os.getpid()

    def hook() -> None:
        libc.prctl(1, signal.SIGTERM)  # 1: PR_SET_PDEATHSIG
        if os.getppid() != parent:  # the grid died before the signal was armed
            os._exit(1)

    return hook


class TrainerLog:
    """A started trainer's output file, ``<root>/<run>.log`` (opened for appending, never
    through a symlink). :meth:`close` it once the trainer has exited: that also drops the lease
    the grid handed the trainer, if the trainer never took it up (it failed before)."""

    def __init__(self, file: Any, run_dir: Path, token: str | None) -> None:
        self.file, self.run_dir, self.token = file, run_dir, token

    def fileno(self) -> int:
        return self.file.fileno()

    def close(self) -> None:
        self.file.close()
        if self.token is not None:
            release_token(self.run_dir, self.token)
            self.token = None


def _open_log(spec: RunSpec) -> Any:
    with sf.open_dir(spec.run_dir.parent, follow=True) as root:
        fd = root.open_fd(f"{spec.name}.log", os.O_WRONLY | os.O_APPEND | os.O_CREAT)
    return os.fdopen(fd, "ab")


def start_run(spec: RunSpec, *, threads: int, env: dict[str, str], log: Any) -> Any:
    """Claim ``spec``'s run dir (its lock) and start its trainer with the lock handed down;
    returns ``(process, log)`` (a :class:`TrainerLog`), or the outcome of a run that is not
    started."""
    unsafe = spec.unsafe()
    if unsafe is not None:
        log(f"  skip   {spec.name} (unreadable: {unsafe}; left alone)")
        return "unreadable"
    spec.run_dir.mkdir(parents=True, exist_ok=True)
    try:
        claim = rd.try_lock(spec.run_dir, role="smile-grid")  # the one test of "held elsewhere"
    except ValueError as err:  # a lock file that is not one (a symlink, a FIFO)
        log(f"  skip   {spec.name} (unreadable: {sf.printable(str(err))}; left alone)")
        return "unreadable"
    if claim is None:
        log(f"  skip   {spec.name} (running elsewhere: {spec.holder()})")
        return "running elsewhere"
    handed_down = False
    try:
        state = spec.state()  # now that it is ours: another grid may have finished it meanwhile
        if state in ("done", "published"):
            log(f"  skip   {spec.name} (finished meanwhile)")
            return "done"
        if state in LEFT_ALONE:
            log(f"  skip   {spec.name} ({state}: {_why_left_alone(spec, state)}; left alone)")
            return state
        resume = state == "partial"
        try:
            out = _open_log(spec)
        except OSError as err:
            log(f"  skip   {spec.name} (its log: {sf.printable(str(err))}; left alone)")
            return "unreadable"
        if claim.lease is not None and claim.lease.took_over is not None:
            gone = claim.lease.took_over
            log(f"  lease  {spec.name}: taken over from {gone.describe()} (expired)")
        proc = subprocess.Popen(
            spec.command(resume=resume, threads=threads),
            stdout=out,
            stderr=subprocess.STDOUT,
            env={**env, **claim.handoff_env()},
            pass_fds=(claim.fd,),
            preexec_fn=_parent_death_signal(),  # only prctl, before exec
        )
        handed_down = True  # its inherited descriptor holds the lock; it takes the lease up
        token = claim.lease.token if claim.lease is not None else None
    finally:
        claim.release(handed_down=handed_down)
    log(f"  start  {spec.name} ({'resume' if resume else 'new'})")
    return proc, TrainerLog(out, spec.run_dir, token)


def run_grid(
    runs: list[RunSpec], *, jobs: int = 1, threads: int | None = None, log: Any = print
) -> dict[str, str]:
    """Run every run that is not done, ``jobs`` at a time; returns ``{name: outcome}``.

    ``threads``: torch/OpenMP threads per run (default: the machine's cores / ``jobs``).
    Outcomes: ``done``, ``failed (exit N)``, or why a run was not started: ``running
    elsewhere``, one of :data:`LEFT_ALONE` (see :meth:`RunSpec.state`), ``stopped`` (a stop was
    requested).
    Ctrl-C and SIGTERM stop the running runs (they resume next time) and re-raise
    :class:`KeyboardInterrupt`.
    """
    if not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs: expected an int >= 1, got {jobs!r}")
    threads = threads or max(1, available_cpus() // jobs)
    todo = [r for r in runs if not r.finished]
    outcome = {r.name: "done" for r in runs if r.finished}
    log(f"smile-grid: {len(runs)} runs, {len(outcome)} done, {len(todo)} to run, {jobs} at a time")
    env = {**os.environ, "OMP_NUM_THREADS": str(threads), "MKL_NUM_THREADS": str(threads)}
    running: dict[subprocess.Popen, tuple[RunSpec, Any, float]] = {}
    roots = sorted({r.run_dir.parent for r in todo})
    announced = Announcement(roots, todo=len(todo), launcher="local")

    def on_sigterm(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt  # SIGTERM stops a grid as Ctrl-C does

    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, on_sigterm) if main_thread else None
    try:
        while todo or running:
            asked = announced.stop_requested()
            if asked == "now":  # from another host (on this one, SIGTERM came too)
                raise KeyboardInterrupt
            if todo and asked:
                log(
                    f"smile-grid: stop requested; {len(todo)} run(s) not started, waiting for "
                    f"the {len(running)} running"
                )
                outcome.update({spec.name: "stopped" for spec in todo})
                todo = []
                continue
            while todo and len(running) < jobs:
                spec = todo.pop(0)
                started = start_run(spec, threads=threads, env=env, log=log)
                if isinstance(started, str):
                    outcome[spec.name] = started
                    continue
                running[started[0]] = (spec, started[1], time.time())
            time.sleep(0.5)
            for proc in [p for p in running if p.poll() is not None]:
                spec, out, t0 = running.pop(proc)
                out.close()
                ok = proc.returncode == 0 and spec.state() == "done"
                minutes = (time.time() - t0) / 60
                if proc.returncode == LEASE_LOST_EXIT:  # another host took it over
                    outcome[spec.name] = "running elsewhere"
                    log(f"  lost   {spec.name} (taken over elsewhere; see its .log)")
                    continue
                outcome[spec.name] = "done" if ok else f"failed (exit {proc.returncode})"
                log(f"  {'done ' if ok else 'FAIL '}  {spec.name} ({minutes:.1f} min)")
    except KeyboardInterrupt:
        if main_thread:  # a second SIGTERM must not cut the clean-up short
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
        log("smile-grid: interrupted; stopping the running runs (they resume next time)")
        for proc in running:
            proc.send_signal(signal.SIGTERM)
        for proc, (spec, out, _) in running.items():
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
            out.close()
            outcome[spec.name] = "interrupted"
        raise
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)
        announced.close()
    return outcome
