"""A run dir: what it holds, who may write it, and what a resume may change.

A run dir belongs to one run of ``smile-train``. This module owns its rules:

* **One writer.** :func:`lock` takes an exclusive ``fcntl.flock`` on ``<run_dir>/.smile-train.lock``
  for the writer's whole life; the kernel drops it when the process dies, so a SIGKILL leaves no
  stale lock. A second writer gets a ValueError naming the holder's pid and host. ``smile-grid``
  takes the same lock before it starts a run (:func:`try_lock`) and hands it to the trainer
  (the open file is inherited; :data:`LOCK_FD_ENV` says which descriptor), so that two grids never
  start one run twice and no status probe races a starting run.
* **Across hosts**, under the flock, the writer holds the run dir's lease
  (:mod:`smile_marl.algos.lease`: host, pid and a heartbeat in ``.smile-train.lease``): a live
  lease of another host refuses every other writer; an expired one (its host died) is taken
  over; a writer whose lease was taken over writes nothing more (:meth:`RunLock.check`).
* **Nothing is overwritten.** :func:`run_files` lists the files a run writes; a fresh run into a
  run dir that holds any of them is refused, unless ``overwrite=true`` moves them aside with
  :func:`move_aside` into ``replaced/<date-time>/``, never deleting them.
* **Plain data only.** :func:`read_config` reads a run dir's ``config.yaml`` with
  ``yaml.safe_load``: no tags, no interpolation, nothing instantiated, no alias expanded
  (:mod:`smile_marl.safe_yaml`), at most :data:`MAX_CONFIG` bytes.
* **Nothing outside the run dir.** Every file of a run dir is opened, written and moved through
  :mod:`smile_marl.safe_files`: no symlink followed, regular files only, bounded reads, atomic
  writes; ``replaced/`` is walked without following a symlink.
* **A resume is the same run.** :func:`resume_changes` lists every setting a resume changes other
  than extending ``total_frames`` and the settings that cannot change results
  (:data:`NEUTRAL_KEYS`).
"""

from __future__ import annotations

import datetime
import fcntl
import json
import math
import os
import socket
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from smile_marl import safe_files as sf
from smile_marl.algos.lease import LEASE_TOKEN_ENV, Lease, read_lease

__all__ = [
    "LOCK_FD_ENV",
    "LOCK_FILE",
    "NEUTRAL_KEYS",
    "RUN_FILES",
    "RunLock",
    "holder",
    "lock",
    "move_aside",
    "read_config",
    "resume_changes",
    "run_files",
    "try_lock",
    "write_config",
]

LOCK_FILE = ".smile-train.lock"
LOCK_FD_ENV = "SMILE_RUN_LOCK_FD"  # set by smile-grid: the inherited descriptor holding the lock
# What a run writes into its dir (a fresh run refuses a dir holding any of them).
RUN_FILES = (
    "config.yaml",
    "metrics.csv",
    "evals.jsonl",
    "eval.json",
    "provenance.jsonl",
    "checkpoint.pt",
    "checkpoint.pt.tmp",
    "learning_curve.png",
    "tensorboard",
    "wandb",
)
REPLACED = "replaced"  # overwrite=true moves old files to <run_dir>/replaced/<date-time>/
MAX_CONFIG = 1024 * 1024  # bytes: the largest config.yaml read from a run dir
# Top-level settings a resume may change: they do not change what the run computes.
NEUTRAL_KEYS = (
    "logger", "device", "threads", "progress", "run_dir", "resume", "overwrite",
    "collector.address", "collector.cpus_per_worker",  # where the workers run, not what
)  # fmt: skip


@dataclass
class RunLock:
    """An exclusive lock on a run dir, held while ``fd`` stays open, and its
    :class:`~smile_marl.algos.lease.Lease` (the guard across hosts)."""

    path: Path
    fd: int
    lease: Lease | None = None

    def check(self) -> None:
        """Before a write: raise :class:`~smile_marl.algos.lease.LeaseLost` if another host
        took the run dir over (this process was paused past its lease's timeout)."""
        if self.lease is not None:
            self.lease.check()

    def record(self, role: str) -> None:
        """Write who holds the lock (pid, host, since, role) into the lock file."""
        info = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "since": datetime.datetime.now().isoformat(timespec="seconds"),
            "role": role,
        }
        data = (json.dumps(info) + "\n").encode()
        os.ftruncate(self.fd, 0)
        os.pwrite(self.fd, data, 0)

    def release(self, *, handed_down: bool = False) -> None:
        """Drop the lock and the lease; ``handed_down``: a child process took both up (its
        inherited descriptor holds the flock, :data:`~smile_marl.algos.lease.LEASE_TOKEN_ENV`
        named the lease), so the lease file stays."""
        if self.lease is not None:
            if handed_down:
                self.lease.handoff()
            else:
                self.lease.release()
            self.lease = None
        if self.fd >= 0:
            os.close(self.fd)  # closing the last descriptor drops the flock
            self.fd = -1

    def handoff_env(self) -> dict[str, str]:
        """The environment a child needs to take this lock and lease up (smile-grid)."""
        env = {LOCK_FD_ENV: str(self.fd)}
        if self.lease is not None:
            env[LEASE_TOKEN_ENV] = self.lease.token
        return env


def _open_lock(run_dir: Path, *, create: bool) -> int | None:
    """The lock file's descriptor (made if missing and ``create``), never through a symlink;
    None if it is missing. A ValueError if it cannot be opened (a symlink, a FIFO, …)."""
    path = run_dir / LOCK_FILE
    try:
        with sf.open_dir(run_dir) as d:
            return d.open_fd(LOCK_FILE, os.O_RDWR | os.O_CREAT if create else os.O_RDONLY)
    except FileNotFoundError:
        return None
    except OSError as err:
        why = err.what if isinstance(err, sf.UnsafeFile) else err.strerror
        raise ValueError(
            f"config run_dir: cannot open {sf.printable(str(path))!r} ({why})"
        ) from None


def _still_the_lock_file(run_dir: Path, fd: int) -> bool:
    """The descriptor ``fd`` is the file that holds the lock file's name now (not one deleted
    or replaced since it was opened)."""
    try:
        st, now = os.fstat(fd), os.lstat(run_dir / LOCK_FILE)
    except OSError:
        return False
    return (st.st_dev, st.st_ino) == (now.st_dev, now.st_ino)


def _flock(fd: int) -> bool:
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def _describe(fd: int) -> str:
    try:
        info = json.loads(os.pread(fd, 4096, 0).decode())
        who = f"pid {int(info['pid'])} on host {info['host']} (since {info['since']})"
        return sf.printable(who, limit=160)
    except (OSError, ValueError, KeyError, TypeError, RecursionError):
        return "another process"


def _inherited(run_dir: Path) -> RunLock | None:
    """The lock smile-grid took for this run dir and passed down (see :data:`LOCK_FD_ENV`)."""
    value = os.environ.pop(LOCK_FD_ENV, None)
    token = os.environ.pop(LEASE_TOKEN_ENV, None)
    if value is None:
        return None
    path = run_dir / LOCK_FILE
    try:
        fd = int(value)
        st, mine = os.fstat(fd), os.lstat(path)
    except (ValueError, OSError):
        return None
    if (st.st_dev, st.st_ino) != (mine.st_dev, mine.st_ino) or not _flock(fd):
        return None  # not this run dir's lock: take it the ordinary way
    os.set_inheritable(fd, False)
    held = RunLock(path, fd)
    _take_lease(held, run_dir, role="smile-train", adopt=token)
    return held


def _take_lease(held: RunLock, run_dir: Path, *, role: str, adopt: str | None = None) -> None:
    """Take the lease under the flock ``held`` (released again if the lease is refused)."""
    try:
        held.lease = Lease.acquire(run_dir, role=role, adopt=adopt)
    except BaseException:
        held.release()
        raise


def lock(run_dir: str | Path, *, wait: float = 2.0) -> RunLock:
    """Take the run dir's lock (made if missing) for the calling process, waiting up to ``wait``
    seconds for a brief holder (a status probe); a ValueError names a lasting holder."""
    run_dir = Path(run_dir)
    inherited = _inherited(run_dir)
    if inherited is not None:
        inherited.record("smile-train")
        assert inherited.lease is not None
        inherited.lease.start_heartbeat()
        return inherited
    deadline = time.monotonic() + wait
    while True:
        fd = _open_lock(run_dir, create=True)
        assert fd is not None
        if _flock(fd):
            if _still_the_lock_file(run_dir, fd):
                break
            os.close(fd)  # locked a file deleted meanwhile: take the one there now
            continue
        if time.monotonic() >= deadline:
            who = _describe(fd)
            os.close(fd)
            raise ValueError(
                f"config run_dir: {run_dir} is in use by {who}; one process writes a run dir "
                "at a time (wait for it, or choose another run_dir)"
            )
        os.close(fd)
        time.sleep(0.05)
    held = RunLock(run_dir / LOCK_FILE, fd)
    _take_lease(held, run_dir, role="smile-train")
    held.record("smile-train")
    assert held.lease is not None
    gone = held.lease.took_over
    if gone is not None and not gone.on_this_host():
        sys.stderr.write(
            f"smile-train: run dir {run_dir}: took over the expired lease of {gone.describe()} "
            f"(its timeout: {gone.timeout:.0f} s)\n"
        )
    held.lease.start_heartbeat()
    return held


def try_lock(run_dir: str | Path, *, role: str) -> RunLock | None:
    """The run dir's lock if nobody holds it (made if missing), else None; never waits."""
    run_dir = Path(run_dir)
    fd = _open_lock(run_dir, create=True)
    assert fd is not None
    if not _flock(fd) or not _still_the_lock_file(run_dir, fd):
        os.close(fd)
        return None
    held = RunLock(run_dir / LOCK_FILE, fd)
    try:
        _take_lease(held, run_dir, role=role)
    except ValueError:
        return None  # leased by a live process of another host
    held.record(role)
    return held


def holder(run_dir: str | Path) -> str | None:
    """Who holds the run dir's lock now (``"pid N on host H (since T)"``), or None."""
    run_dir = Path(run_dir)
    lease = read_lease(run_dir)
    try:
        fd = _open_lock(run_dir, create=False)
    except ValueError:
        fd = None  # not a lock file (a planted symlink or FIFO): only the lease can tell
    if fd is None:  # never locked here: a writer on another host may hold its lease
        live_elsewhere = lease is not None and lease.live() and not lease.on_this_host()
        return lease.describe() if live_elsewhere else None
    try:
        if _flock(fd):  # our probe held it for an instant and drops it on close
            if lease is not None and lease.live() and not lease.on_this_host():
                return lease.describe()  # a writer on another host (flock not shared)
            return None
        if lease is not None and (lease.live() or lease.on_this_host()):
            return lease.describe()
        return _describe(fd)
    finally:
        os.close(fd)


def run_files(run_dir: str | Path) -> list[str]:
    """The run files ``run_dir`` holds, by name (empty: a new or empty run dir)."""
    run_dir = Path(run_dir)
    return [name for name in RUN_FILES if sf.lexists(run_dir / name)]


def move_aside(run_dir: str | Path, names: list[str]) -> Path:
    """Move ``names`` from ``run_dir`` into ``run_dir/replaced/<date-time>/`` (a folder made
    fresh; ``replaced`` must be a real folder of the run dir: a symlink there is refused);
    returns it."""
    run_dir = Path(run_dir)
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    try:
        with sf.open_dir(run_dir) as d, d.subdir(REPLACED, create=True) as replaced:
            n, name = 1, stamp
            while True:
                try:
                    os.mkdir(name, 0o777, dir_fd=replaced.fd)
                    break
                except FileExistsError:
                    n += 1
                    name = f"{stamp}-{n}"
            with replaced.subdir(name) as dest:
                for item in names:
                    d.move_to(item, dest)
                dest.sync()
            d.sync()
    except sf.UnsafeFile as err:
        raise ValueError(f"config run_dir: cannot move old files aside: {err}") from None
    return run_dir / REPLACED / name


def read_config(path: str | Path, *, sections: bool = True) -> dict[str, Any]:
    """A run dir's ``config.yaml`` as plain data (``yaml.safe_load``); a ValueError naming the
    file for anything that is not a resolved smile-train config (a mapping with ``env``, ``doi``
    and ``algo`` sections, unless ``sections=False``; no ``${…}`` interpolation)."""
    import yaml

    from smile_marl.safe_yaml import load_plain_yaml

    path = Path(path)
    where = f"run config {sf.printable(str(path))!r}"
    try:
        data = load_plain_yaml(sf.read_text(path, limit=MAX_CONFIG), where)
    except FileNotFoundError:
        raise ValueError(f"{where}: no such file") from None
    except sf.UnsafeFile as err:
        raise ValueError(f"{where}: {err.what}") from None
    except (OSError, UnicodeDecodeError) as err:
        raise ValueError(f"{where}: unreadable ({err})") from None
    except yaml.YAMLError as err:
        where = getattr(err, "problem_mark", None)
        at = f" at line {where.line + 1}" if where is not None else ""
        if isinstance(err, yaml.constructor.ConstructorError):
            raise ValueError(
                f"run config {str(path)!r}: not valid YAML{at}: a tag that plain YAML does not "
                f"load ({err.problem}); nothing in it was constructed"
            ) from None
        raise ValueError(f"run config {str(path)!r}: not valid YAML{at}") from None
    if not isinstance(data, dict):
        raise ValueError(
            f"run config {str(path)!r}: expected a mapping of settings, got {type(data).__name__}"
        )
    for section in ("env", "doi", "algo") if sections else ():
        if not isinstance(data.get(section), dict):
            raise ValueError(f"run config {str(path)!r}: missing the {section!r} section")
    for key, value in _flatten(data).items():
        if isinstance(value, str) and "${" in value:
            raise ValueError(
                f"run config {str(path)!r}: {key} holds an interpolation ({value!r}); a run "
                "dir's config is resolved plain YAML"
            )
    return data


def write_config(path: str | Path, resolved: dict[str, Any]) -> None:
    """Write the resolved config as YAML atomically (a temporary file renamed over ``path``)."""
    from omegaconf import OmegaConf

    sf.write_atomic(path, OmegaConf.to_yaml(OmegaConf.create(resolved)))


def _flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict) and v:
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


_ABSENT = "(absent)"


#: Keys added to the config after runs were made without them: absent means this value.
ABSENT_MEANS: dict[str, Any] = {
    "plugins": [], "collector.name": "local", "env.partition": "joints",
}  # fmt: skip


def resume_changes(saved: dict[str, Any], new: dict[str, Any]) -> dict[str, tuple[Any, Any]]:
    """``{key: (saved, new)}`` for every setting a resume may not change.

    Allowed: ``total_frames`` growing (extending the run), and every key under
    :data:`NEUTRAL_KEYS`. Everything else, keys present on one side only included, must be equal.
    """
    from smile_marl.algos.config import with_moved_keys

    # a run saved before a key moved (doi.critic → algo.model.critic) is compared at its new place
    a, b = _flatten(with_moved_keys(saved)), _flatten(with_moved_keys(new))
    if "algo.frames_per_batch" in a and "algo.frames_per_batch" not in b:
        # CEM's and DDPG's groups carried ppo.yaml's keys, unread, until they held only their
        # own: a run saved then is compared on the keys its rule reads
        a = {k: v for k, v in a.items() if not k.startswith("algo.") or k in b}
    changes: dict[str, tuple[Any, Any]] = {}
    for key in sorted(a.keys() | b.keys()):
        if key in NEUTRAL_KEYS or key.split(".")[0] in NEUTRAL_KEYS:
            continue
        old, now = a.get(key, _ABSENT), b.get(key, _ABSENT)
        if key in ABSENT_MEANS:  # a key added since: a saved run without it had its default
            old = ABSENT_MEANS[key] if old is _ABSENT else old
            now = ABSENT_MEANS[key] if now is _ABSENT else now
        if _same(old, now):
            continue
        if key == "total_frames" and _is_int(old) and _is_int(now) and now > old:
            continue  # extending the run
        changes[key] = (old, now)
    return changes


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return (type(a) is type(b) and a == b) or (_num(a) and _num(b) and a == b)


def _num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


@dataclass
class OpenedRun:
    """A run dir ready for its one writer: :func:`open_run`'s result."""

    run_dir: Path
    checkpoint_path: Path
    resolved: dict[str, Any]  # the run's config, resolved (what config.yaml holds)
    lock: RunLock
    checkpoint: dict[str, Any] | None  # resume: the checkpoint, safely loaded and checked
    extends: bool = False  # resume: a finished run to a larger total_frames
    completed: dict[str, Any] | None = None  # a finished run: its eval.json (nothing to train)

    def begin_extension(self) -> None:
        """An extension has written its first checkpoint (at the larger ``total_frames``): the
        finished budget's ``eval.json``, curve and ``config.yaml`` move to ``replaced/`` and the
        new config is written. Until then the finished run is intact: an extension that fails
        while building, or is killed before its first checkpoint, leaves it as it was."""
        if not self.extends:
            return
        self.lock.check()
        names = ("eval.json", "learning_curve.png", "config.yaml")
        move_aside(self.run_dir, [n for n in names if sf.lexists(self.run_dir / n)])
        write_config(self.run_dir / "config.yaml", self.resolved)
        self.extends = False

    def write_config(self) -> None:
        """Write ``config.yaml`` for a fresh run, and the provenance of this start or resume
        (:func:`record_provenance`). The trainer calls it when everything is built, right
        before its first checkpoint, so that a run dir holding a config holds a checkpoint too
        (but for a kill in those milliseconds)."""
        self.lock.check()
        if self.checkpoint is None:
            write_config(self.run_dir / "config.yaml", self.resolved)
            record_provenance(self.run_dir, event="start", frames=0)
        else:
            record_provenance(self.run_dir, event="resume", frames=self.checkpoint["frames"])

    def open_logger(self, s: Any, *, resume_from: int | None) -> Any:
        """After the first checkpoint: :meth:`write_config`, then the run's
        :class:`~smile_marl.algos.logging.MetricLogger` (on a resume, its rows after iteration
        ``resume_from`` dropped). A run dir holding a config or metrics thus always holds a
        checkpoint, and a checkpoint alone (a kill in between) resumes: it carries the config."""
        from smile_marl.algos.logging import MetricLogger

        self.write_config()
        logger = MetricLogger(
            self.run_dir, s.logger, run_name=self.run_dir.name, config=self.resolved,
            resume=s.resume, guard=self.lock.check,
        )  # fmt: skip
        if resume_from is not None:
            logger.truncate(resume_from)
        return logger


def default_run_dir(s: Any) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    return Path("runs").resolve() / f"{s.env_name}__{s.method}__{s.seed}__{stamp}"


def open_run(cfg: Any, s: Any) -> OpenedRun:
    """Make or reopen the run dir of ``cfg`` (``s``: its TrainSettings) for the calling process.

    Takes the run dir's lock first, then checks, before anything is written:

    * a fresh run (``resume=false``): the dir holds no run file, or ``overwrite=true`` moves them
      to ``replaced/<date-time>/`` (``config.yaml`` is written by :meth:`OpenedRun.write_config`);
    * ``resume=true``: a checkpoint that loads safely, a ``config.yaml``, and no change of
      setting (:func:`resume_changes`) against either; a finished run (``eval.json``) only with a
      larger ``total_frames``, its ``eval.json``, curve and old ``config.yaml`` then moved aside.

    Every refusal is a ValueError naming the run dir, the files or the keys, and the lock is
    released again.
    """
    from omegaconf import OmegaConf

    from smile_marl.algos.checkpoint import load_checkpoint

    resolved = OmegaConf.to_container(cfg, resolve=True) if OmegaConf.is_config(cfg) else cfg
    assert isinstance(resolved, dict)
    # absolute, but not resolved: a run dir that is itself a symlink is refused, not followed
    run_dir = (
        Path(os.path.abspath(Path(str(cfg["run_dir"])).expanduser())) if cfg["run_dir"] else None
    )
    run_dir = run_dir or default_run_dir(s)
    check_run_dir_path(run_dir)
    held = lock(run_dir)
    extends, completed = False, None
    try:
        ckpt_path = run_dir / "checkpoint.pt"
        present = run_files(run_dir)
        checkpoint = None
        if s.resume:
            checkpoint, extends, completed = _check_resume(
                run_dir, ckpt_path, resolved, load_checkpoint
            )
        elif present:
            if not s.overwrite:
                raise ValueError(
                    f"config run_dir: {run_dir} already holds a run ({', '.join(present)}); "
                    "pass resume=true to continue it, overwrite=true to move its files to "
                    f"{REPLACED}/<date-time>/ there and start afresh, or choose another run_dir"
                )
            move_aside(run_dir, present)
    except BaseException:
        held.release()
        raise
    return OpenedRun(run_dir, ckpt_path, resolved, held, checkpoint, extends, completed)


def check_run_dir_path(run_dir: Path) -> None:
    """Make the run dir if missing; a ValueError if it is not a writable folder of its own (a
    file, a symlink to one)."""
    if run_dir.is_symlink():
        raise ValueError(
            f"config run_dir: {run_dir} is a symbolic link (never followed: a run dir is a "
            "folder of its own); name the folder it points to"
        )
    if sf.lexists(run_dir) and not run_dir.is_dir():
        raise ValueError(f"config run_dir: {run_dir} exists and is not a folder")
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        sf.open_dir(run_dir).close()
    except sf.UnsafeFile as err:
        raise ValueError(f"config run_dir: {err}") from None
    except OSError as err:
        raise ValueError(f"config run_dir: cannot make {run_dir} ({err.strerror})") from None
    if not os.access(run_dir, os.W_OK | os.X_OK):
        raise ValueError(f"config run_dir: {run_dir} is not writable")


def _describe_changes(changes: dict[str, tuple[Any, Any]]) -> str:
    return "; ".join(f"{k}: {a!r} -> {b!r}" for k, (a, b) in changes.items())


def _check_resume(
    run_dir: Path, ckpt_path: Path, resolved: dict[str, Any], load: Any
) -> tuple[dict[str, Any], bool, dict[str, Any] | None]:
    """The checkpoint to resume from, whether the resume extends a finished run, and (a
    finished run whose curve a kill left out, redrawn now) its final evaluation."""
    if not sf.lexists(ckpt_path):
        raise ValueError(f"config resume=true: no checkpoint at {ckpt_path}")
    ck = load(ckpt_path)
    theirs = ck.get("config")
    if not isinstance(theirs, dict):
        raise ValueError(f"checkpoint {str(ckpt_path)!r}: holds no config")
    config_path = run_dir / "config.yaml"
    # No config.yaml: killed between the first checkpoint and the config; the checkpoint's copy
    # stands for it (and config.yaml is written again).
    saved = read_config(config_path) if config_path.exists() else theirs
    for what, config in (("config.yaml", saved), ("checkpoint.pt", theirs)):
        changes = resume_changes(config, resolved)
        if changes:
            raise ValueError(
                f"config resume=true: the run in {run_dir} was started with other settings "
                f"({what}): {_describe_changes(changes)}; a resume continues a run with its own "
                "settings (only total_frames may grow, and "
                f"{', '.join(NEUTRAL_KEYS)} may change): start a new run_dir to change them"
            )
    want = resolved.get("total_frames")
    if sf.lexists(run_dir / "eval.json") and want == saved.get("total_frames"):
        if not sf.lexists(run_dir / "learning_curve.png"):  # a kill between the two
            from smile_marl.algos.episodes import plot_learning_curve, read_final

            completed = read_final(run_dir)
            plot_learning_curve(run_dir)
            return ck, False, completed
        raise ValueError(
            f"config resume=true: the run in {run_dir} is finished (eval.json); nothing to "
            "resume; raise total_frames to extend it"
        )
    # extending: the finished budget's files move aside at the extension's first checkpoint
    extends = want != saved.get("total_frames") and sf.lexists(run_dir / "eval.json")
    if want != saved.get("total_frames") and not extends:  # a partial run to a larger budget
        move_aside(run_dir, [n for n in ("learning_curve.png", "config.yaml")
                             if sf.lexists(run_dir / n)])  # fmt: skip
        write_config(config_path, resolved)
    elif not sf.lexists(config_path):
        write_config(config_path, resolved)
    return ck, extends, None


PROVENANCE = "provenance.jsonl"
VERSIONED = ("torch", "torchrl", "tensordict", "mujoco", "numpy", "gymnasium", "pettingzoo")


def source_commit() -> str | None:
    """The git commit of the smile_marl source that runs (``None`` outside a git checkout);
    ``SMILE_COMMIT`` stands in where the checkout has no git metadata. A checkout with
    uncommitted changes to tracked files gets ``+dirty``."""
    import subprocess

    src = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(
            ["git", "-C", str(src), "rev-parse", "HEAD"],
            capture_output=True, text=True, timeout=10, check=True,
        ).stdout.strip()  # fmt: skip
        dirty = subprocess.run(
            ["git", "-C", str(src), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True, text=True, timeout=10, check=True,
        ).stdout.strip()  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return os.environ.get("SMILE_COMMIT") or None
    return head + ("+dirty" if dirty else "")


def record_provenance(run_dir: Path, *, event: str, frames: int) -> None:
    """Append what runs this segment of the run (a start or a resume) to ``provenance.jsonl``:
    the commit, the versions of the packages its numbers depend on, Python, host and time."""
    import platform
    from importlib import metadata

    import smile_marl

    versions = {}
    for name in VERSIONED:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    rec = {
        "event": event,
        "frames": frames,
        "time": datetime.datetime.now().isoformat(timespec="seconds"),
        "commit": source_commit(),
        "smile_marl": smile_marl.__version__,
        "versions": versions,
        "python": platform.python_version(),
        "host": socket.gethostname(),
        "pid": os.getpid(),
    }
    sf.append_text(run_dir / PROVENANCE, json.dumps(rec) + "\n")
