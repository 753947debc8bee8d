"""The study's raw evidence: one JSON per finished run, its curve, and the derived results table.

    python -m smile_marl.study export --root RUNS [--out docs/study]   # new finished runs
    python -m smile_marl.study results [--out docs/study]               # results.csv from JSONs
    python -m smile_marl.study report [--out docs/study]                # the report, from JSONs

:func:`export_run` reads a finished run dir (``config.yaml``, ``evals.jsonl``, ``eval.json``,
``metrics.csv``, ``provenance.jsonl``; for graph methods the final checkpoint, through
:func:`smile_marl.study.doi.graph_diagnostics`) and writes ``<out>/runs/<run>.json`` and
``<out>/curves/<run>.csv`` (``<run>``: ``<env>__<method>__<seed>``, a run of the study's design
in ``<out>/study.yml``). It refuses a run that did not run the registered commit
(``<out>/REGISTRATION.md``) with clean sources on every segment, and never overwrites an
exported run with other content. :func:`derive_results` writes
``<out>/results.csv`` (``env,method,seed,frames,return``: the final evaluation's mean) from the
JSONs alone.
"""

from __future__ import annotations

import contextlib
import csv
import fcntl
import io
import json
import math
import os
import re
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from smile_marl.runs import safe_files as sf
from smile_marl.runs.results import read_final
from smile_marl.study.records import read_record

__all__ = ["derive_results", "export", "export_run", "registered_commit"]

_CURVE_COLUMNS = (
    ("frames", "frames"),
    ("charts/episodic_return", "episodic_return"),
    ("eval/return_mean", "eval_return"),
    ("doi/row_entropy", "doi_row_entropy"),
    ("charts/SPS", "sps"),
    ("time/update", "update_s"),
)


def registered_commit(out: str | Path) -> str:
    """The commit named in ``<out>/REGISTRATION.md`` (``registered commit: <40 hex digits>``)."""
    path = Path(out) / "REGISTRATION.md"
    try:
        text = path.read_text()
    except OSError as err:
        raise ValueError(f"registration {str(path)!r}: unreadable ({err.strerror})") from None
    m = re.search(r"registered commit:\s*`?([0-9a-f]{40})`?", text)
    if m is None:
        raise ValueError(f"registration {str(path)!r}: no 'registered commit: <40 hex digits>'")
    return m.group(1)


def _jsonl(path: Path) -> list[dict[str, Any]]:
    try:
        text = sf.read_text(path)
    except FileNotFoundError:
        raise ValueError(f"run file {str(path)!r}: missing") from None
    except OSError as err:
        raise ValueError(f"run file {str(path)!r}: unreadable ({err})") from None
    out = []
    for n, line in enumerate(text.splitlines(), 1):
        try:
            rec = json.loads(line)
        except (ValueError, RecursionError):
            raise ValueError(f"run file {str(path)!r} line {n}: not JSON") from None
        if not isinstance(rec, dict):
            raise ValueError(f"run file {str(path)!r} line {n}: not a JSON object")
        out.append(rec)
    return out


def _curve(run_dir: Path) -> list[dict[str, str]]:
    try:
        text = sf.read_text(run_dir / "metrics.csv")
    except OSError as err:
        raise ValueError(f"run {run_dir.name}: metrics.csv unreadable ({err})") from None
    rows = list(csv.DictReader(io.StringIO(text, newline="")))
    return [{new: r.get(old, "") for old, new in _CURVE_COLUMNS} for r in rows]


def _median(rows: list[dict[str, str]], key: str) -> float | None:
    vals = [float(r[key]) for r in rows if r.get(key) not in ("", None)]
    return float(np.median(vals)) if vals else None


def export_run(
    run_dir: str | Path,
    out: str | Path,
    *,
    commit: str,
    frames: int,
    graph_methods: Sequence[str] = (),
    diagnostics: bool = True,
    keep_episodes: int = 0,
) -> Path | None:
    """Export the finished run in ``run_dir`` into ``out``; returns the JSON's path, or None for
    a run that is not finished yet. A ValueError names what is wrong with a finished one.
    ``frames``: the study's budget (a run finished before it is refused); ``graph_methods``:
    the methods whose learned graph is diagnosed (:func:`~smile_marl.study.doi.graph_diagnostics`,
    unless ``diagnostics`` is false); ``keep_episodes`` > 0: their per-step rows of that many
    final-evaluation episodes are written to ``<out>/doi_rows/<run>.json`` and ``.bin.gz``
    (:mod:`smile_marl.study.doi_rows`) and the diagnostics are those of the stored rows."""
    from smile_marl.runs.run_config import read_config

    run_dir, out = Path(run_dir), Path(out)
    name = run_dir.name
    parts = name.split("__")
    if len(parts) != 3 or not parts[2].isdigit():
        raise ValueError(f"run dir {str(run_dir)!r}: expected <env>__<method>__<seed>")
    env, method, seed = parts[0], parts[1], int(parts[2])
    ev_path = run_dir / "eval.json"
    if not sf.lexists(ev_path):
        return None
    final = read_final(run_dir)
    if final["frames"] < frames:
        raise ValueError(f"run {name}: finished at {final['frames']} frames, not {frames}")
    config = read_config(run_dir / "config.yaml")
    if config.get("seed") != seed or config["env"].get("name") != env:
        raise ValueError(f"run {name}: its config.yaml says env {config['env'].get('name')!r}, "
                         f"seed {config.get('seed')!r}")  # fmt: skip
    provenance = _jsonl(run_dir / "provenance.jsonl")
    commits = sorted({p.get("commit") for p in provenance}, key=str)
    if commits != [commit]:
        raise ValueError(
            f"run {name}: ran commit(s) {commits}, not the registered {commit} (with clean sources)"
        )
    evals = _jsonl(run_dir / "evals.jsonl")
    if not evals or not evals[-1]["final"] or evals[-1]["returns"] != final["returns"]:
        raise ValueError(f"run {name}: evals.jsonl does not end with the final evaluation")
    curve = _curve(run_dir)
    record: dict[str, Any] = {
        "env": env,
        "method": method,
        "seed": seed,
        "frames": final["frames"],
        "commit": commit,
        "versions": provenance[0]["versions"],
        "provenance": provenance,
        "config": config,
        "evals": [
            {"frames": e["frames"], "final": e["final"], "returns": e["returns"]} for e in evals
        ],
        "final": {k: final[k] for k in ("mean", "std", "episodes", "returns")},
        "cost": {
            "median_update_s": _median(curve, "update_s"),
            "median_sps": _median(curve, "sps"),
        },
    }
    if method in graph_methods:
        last = [r["doi_row_entropy"] for r in curve if r["doi_row_entropy"] != ""]
        doi: dict[str, Any] = {"training_row_entropy_last": float(last[-1]) if last else None}
        if diagnostics:
            from smile_marl.study.doi import graph_diagnostics

            ev = graph_diagnostics(
                run_dir, final_returns=final["returns"], seed=seed, keep_episodes=keep_episodes
            )
            if "rows" in ev:
                ev["rows"] = _keep_rows(ev["rows"], out / DOI_ROWS / name)
            doi["evaluation"] = ev
        record["doi"] = doi
    text = json.dumps(record, indent=1, sort_keys=True) + "\n"
    path = out / "runs" / f"{name}.json"
    if path.exists():
        if path.read_text() != text:
            raise ValueError(
                f"run {name}: {path} exists with other content; exports never overwrite"
            )
        return path
    path.parent.mkdir(parents=True, exist_ok=True)
    (out / "curves").mkdir(parents=True, exist_ok=True)
    with open(out / "curves" / f"{name}.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=[new for _, new in _CURVE_COLUMNS])
        w.writeheader()
        w.writerows(curve)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    tmp.replace(path)
    return path


DOI_ROWS = "doi_rows"  # the per-step graph evidence's folder in a study


def _keep_rows(rows: Any, stem: Path) -> dict[str, Any]:
    """Write ``rows`` at ``stem`` (or find the same rows there from an interrupted export);
    the run JSON's reference to them."""
    import numpy as np

    from smile_marl.study.doi_rows import read_rows, write_rows

    meta = stem.with_name(stem.name + ".json")
    if sf.lexists(meta):
        old = read_rows(stem)
        same = all(np.array_equal(getattr(old, k), getattr(rows, k))
                   for k in ("doi", "posture", "episode"))  # fmt: skip
        if not same:
            raise ValueError(f"doi rows {str(stem)!r}: exist with other rows; never overwritten")
    else:
        write_rows(rows, stem)
    info = json.loads(sf.read_text(meta))
    return {"file": f"{DOI_ROWS}/{stem.name}", "episodes": info["episodes"],
            "sha256": info["sha256"]}  # fmt: skip


EXPORT_LOCK = ".export.lock"


@contextlib.contextmanager
def _exclusive(out: Path, log: Any) -> Iterator[None]:
    """Hold ``<out>/.export.lock`` (an ``flock``): one export into ``out`` at a time, so that two
    (a loop and a hand, say) never export one run twice at once; a second one waits."""
    out.mkdir(parents=True, exist_ok=True)
    with open(out / EXPORT_LOCK, "a") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            log(f"  another export into {out} is running; waiting for it")
            fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def export(root: str | Path, out: str | Path, *, log: Any = print) -> list[Path]:
    """Export every finished run under ``root`` that ``out`` does not hold yet (one export into
    ``out`` at a time: a second waits for the first, then skips what it exported)."""
    from smile_marl.study.spec import load_study

    root, out = Path(root), Path(out)
    spec = load_study(out)
    commit = registered_commit(out)
    if not root.is_dir():
        raise ValueError(f"export --root: {str(root)!r} is not a folder of run dirs")
    done = []
    with _exclusive(out, log):
        for d in sorted(p for p in root.iterdir() if p.is_dir() and p.name.count("__") == 2):
            if (out / "runs" / f"{d.name}.json").exists():
                continue
            env, method, seed = d.name.split("__")
            if (
                (env, method) not in spec.planned
                or not seed.isdigit()
                or (int(seed) not in spec.seeds_of(env))
            ):
                raise ValueError(
                    f"run dir {sf.printable(str(d))!r}: not a run of the study's design "
                    f"(<robot>__<method>__<seed> of {out / 'study.yml'})"
                )
            path = export_run(
                d,
                out,
                commit=commit,
                frames=spec.frames,
                graph_methods=spec.graph_methods,
                keep_episodes=spec.doi_rows_episodes,
            )
            if path is not None:
                log(f"  exported {d.name}")
                done.append(path)
        derive_results(out)
    return done


def derive_results(out: str | Path) -> Path:
    """``<out>/results.csv`` from ``<out>/runs/*.json``: one row per run, sorted."""
    out = Path(out)
    rows = []
    for path in sorted((out / "runs").glob("*.json")):
        r = read_record(path)
        mean = float(np.mean(r["final"]["returns"]))
        if not math.isclose(mean, r["final"]["mean"], rel_tol=1e-12, abs_tol=1e-9):
            raise ValueError(f"run file {str(path)!r}: final mean disagrees with its returns")
        rows.append((r["env"], r["method"], r["seed"], r["frames"], r["final"]["mean"]))
    table = out / "results.csv"
    with open(table, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["env", "method", "seed", "frames", "return"])
        for env, method, seed, frames, ret in sorted(rows):
            w.writerow([env, method, seed, frames, repr(float(ret))])
    return table
