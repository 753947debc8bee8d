"""How structured the learned graphs are: each run's DoI row entropy at the end of training.

Reads ``metrics.csv`` of every finished run under ``--root`` (default ``runs/grid``) whose method
learns a graph, and prints, per robot and method, the last iteration's ``doi/row_entropy`` (the
mean over agents of the entropy of their DoI row) next to its maximum, the entropy of a uniform
row over the agent's support (``ln n`` for a dense graph over ``n`` agents, ``ln(k + 1)`` for
A-PODT's default sparse support). A ratio near 1 means the graph stayed uniform: the enhanced
state is an even average and the "graph" carries no structure.

    python benchmarks/doi_entropy.py [--root runs/grid] [--frames 1000000]
"""

from __future__ import annotations

import argparse
import csv
import math
import warnings
from collections import defaultdict
from pathlib import Path

warnings.filterwarnings("ignore")


def support_size(config: Path) -> int | None:
    """Entries per DoI row of the run whose resolved ``config.yaml`` this is: ``n`` for a dense
    graph, ``top_k + 1`` for A-PODT's sparse support; ``None`` for a run without a graph."""
    from omegaconf import OmegaConf

    import smile_marl
    from smile_marl.algos.config import derive

    s = derive(OmegaConf.load(config))  # resolves top_k=auto as smile-train does
    if s.method == "none" or s.view != "joints":
        return None
    if s.method == "apodt" and s.doi_kwargs.get("support") == "podt":
        return int(s.doi_kwargs["top_k"]) + 1
    return len(smile_marl.make(s.env_id).possible_agents)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", default="runs/grid")
    ap.add_argument("--frames", type=int, default=1_000_000, help="only runs at this budget")
    args = ap.parse_args(argv)
    rows: dict[tuple[str, str], list[tuple[str, float, float]]] = defaultdict(list)
    for run in sorted(Path(args.root).glob("*__*__*")):
        metrics = run / "metrics.csv"
        if not metrics.is_file():
            continue
        env, method, seed = run.name.split("__")
        with metrics.open() as f:
            table = list(csv.DictReader(f))
        last = table[-1] if table else None
        if last is None or int(last["frames"]) < args.frames or not last.get("doi/row_entropy"):
            continue
        entropy = float(last["doi/row_entropy"])
        k = support_size(run / "config.yaml") if (run / "config.yaml").is_file() else None
        if k is None or entropy == 0.0:
            continue  # no graph (IPPO, MAPPO, PPO) or no config to read it from
        rows[env, method].append((seed, entropy, math.log(k)))
    print("| robot | method | seeds | row entropy at the end (each seed) | uniform row | ratio |")
    print("| --- | --- | --- | --- | --- | --- |")
    for (env, method), runs in sorted(rows.items()):
        mean = sum(e for _, e, _ in runs) / len(runs)
        top = runs[0][2]
        each = ", ".join(f"{e:.2f}" for _, e, _ in runs)
        ratio = mean / top if top else float("nan")
        print(f"| {env} | {method} | {len(runs)} | {each} | {top:.2f} | {ratio:.2f} |")


if __name__ == "__main__":
    main()
