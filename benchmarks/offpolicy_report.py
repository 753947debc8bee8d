"""The exploratory off-policy learning table and curves, from the committed evidence.

Reads each run's ``evals.jsonl`` (every periodic evaluation's per-episode returns) and
``provenance.jsonl`` under ``--runs`` (``<env>__<rule>[_<doi>]__<seed>/``, as
``benchmarks/learning_offpolicy.sh`` names them; files read without following links, with size
limits) and writes ``README.md``'s table part (``--out``/``table.md``: each run's evaluations,
the last one's mean, the frames, the wall-clock hours at its last logged row, the commit and
the versions it ran on) and ``curves.png``
(the evaluation mean against frames, one line per run). Seeds 0–2 are tuning seeds: the table
is exploratory, never a result.

    python benchmarks/offpolicy_report.py [--runs docs/results/offpolicy/runs]
        [--out docs/results/offpolicy]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from smile_marl.runs import safe_files as sf

MAX_EVALS = 1000  # lines of evals.jsonl read


def _jsonl(path: Path) -> list[dict[str, Any]]:
    if not sf.lexists(path):
        return []
    out = []
    for line in sf.read_text(path).splitlines()[:MAX_EVALS]:
        value = json.loads(line)
        if isinstance(value, dict):
            out.append(value)
    return out


def _wall_s(path: Path) -> float | None:
    """The run's wall-clock seconds at its last logged row (``metrics.csv``'s ``time``)."""
    import csv

    if not sf.lexists(path):
        return None
    rows = list(csv.DictReader(sf.read_text(path).splitlines()))
    try:
        return float(rows[-1]["time"]) if rows else None
    except (KeyError, ValueError):
        return None


def load(runs: Path) -> list[dict[str, Any]]:
    table = []
    for d in sorted(p for p in runs.iterdir() if p.is_dir() and not p.is_symlink()):
        parts = d.name.split("__")
        if len(parts) != 3:
            continue
        env, name, seed = parts
        evals = [e for e in _jsonl(d / "evals.jsonl") if isinstance(e.get("returns"), list)]
        prov = _jsonl(d / "provenance.jsonl")
        wall = _wall_s(d / "metrics.csv")
        points = [(int(e["frames"]), sum(e["returns"]) / len(e["returns"])) for e in evals]
        table.append({
            "env": env, "name": name, "seed": int(seed), "points": points,
            "final": bool(evals and evals[-1].get("final")),
            "commit": prov[0].get("commit") if prov else None, "wall_s": wall,
            "versions": prov[0].get("versions", {}) if prov else {},
        })  # fmt: skip
    return table


def render(table: list[dict[str, Any]]) -> str:
    lines = [
        "| robot | rule | seed | frames | evaluations (mean return, 10 episodes each) | last | "
        "finished | wall h |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in table:
        pts = ", ".join(f"{v:.0f}" for _, v in r["points"])
        last = f"{r['points'][-1][1]:.0f}" if r["points"] else ""
        frames = r["points"][-1][0] if r["points"] else 0
        wall = f"{r['wall_s'] / 3600:.2f}" if r.get("wall_s") else ""
        lines.append(f"| {r['env']} | `{r['name']}` | {r['seed']} | {frames:,} | {pts} | "
                     f"{last} | {'yes' if r['final'] else 'no'} | {wall} |")  # fmt: skip
    commits = sorted({str(r["commit"]) for r in table})
    versions = sorted({json.dumps(r["versions"], sort_keys=True) for r in table})
    lines += ["", f"Commit(s): {', '.join(commits)}; versions: {'; '.join(versions)}."]
    return "\n".join(lines) + "\n"


def plot(table: list[dict[str, Any]], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    envs = sorted({r["env"] for r in table})
    fig, axes = plt.subplots(1, len(envs), figsize=(5 * len(envs), 3.5), squeeze=False)
    for ax, env in zip(axes[0], envs, strict=True):
        for r in (r for r in table if r["env"] == env and r["points"]):
            xs, ys = zip(*r["points"], strict=True)
            ax.plot(xs, ys, marker="o", label=f"{r['name']} s{r['seed']}")
        ax.set_title(env)
        ax.set_xlabel("frames")
        ax.set_ylabel("evaluation return")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "curves.png", dpi=110)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=Path, default=Path("docs/results/offpolicy/runs"))
    ap.add_argument("--out", type=Path, default=Path("docs/results/offpolicy"))
    args = ap.parse_args()
    table = load(args.runs)
    (args.out / "table.md").write_text(render(table), encoding="utf-8")
    plot(table, args.out)
    print(render(table))


if __name__ == "__main__":
    main()
