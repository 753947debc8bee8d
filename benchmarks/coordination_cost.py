"""Cost per update of each DoI method as the number of agents grows (the paper's cost claim).

For a batch of 4096 observations (L = 2, G = 5, HalfCheetah's layout) and n agents, one update
is what a trainer does per minibatch:

* every method: the coordination forward, a linear policy head on ``ŝ``, and the backward pass;
* ``podt`` and ``apodt``: plus the predictors' supervised loss, forward and backward;
* ``apodt``: plus eq. 5's gradient mixing (``mix_gradients``).

``podt`` runs with ``layout="compact"`` too, and ``apodt`` with ``support="podt"`` (attention over
each agent's PODT links only). Times are medians of ``--reps`` runs after a warm-up, on CPU with
the machine's threads; the table also gives each method's time relative to ``none`` at the same
n and, for the growth in n, relative to its own time at n = 6.

    python benchmarks/coordination_cost.py [--agents 2 6 17 40] [--batch 4096] [--reps 5]
        [--plot docs/results/coordination_cost.png]

``--plot`` also draws ms per update against n on log-log axes, one line per method.
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch
from tensordict import TensorDict

from smile_marl import coordination

L, G = 2, 5
VARIANTS = {
    "none": ("none", {}),
    "full": ("full", {}),
    "physical": ("physical", {}),
    "attention": ("attention", {}),
    "podt": ("podt", {"top_k": 2}),
    "podt (compact)": ("podt", {"top_k": 2, "layout": "compact"}),
    "apodt": ("apodt", {"top_k": 2}),
    "apodt (support=podt)": ("apodt", {"top_k": 2, "support": "podt"}),
}


def _chain(n: int) -> torch.Tensor:
    return torch.diag(torch.ones(n - 1), 1) + torch.diag(torch.ones(n - 1), -1)


def time_update(method: str, kwargs: dict, n: int, batch: int, reps: int) -> float:
    torch.manual_seed(0)
    if method == "physical":
        kwargs = {**kwargs, "adjacency": _chain(n)}
    if method in ("podt", "apodt"):
        kwargs = {**kwargs, "top_k": min(kwargs["top_k"], n - 1)}
    module = coordination.make(method, n_agents=n, local_dim=L, global_dim=G, **kwargs)
    head = torch.nn.Linear(module.enhanced_dim, 1)
    td = TensorDict(
        {
            ("joint", "observation"): torch.randn(batch, n, L + G),
            ("joint", "action"): torch.randn(batch, n, 1),
            ("next", "joint", "observation"): torch.randn(batch, n, L + G),
        },
        batch_size=[batch],
    )
    obs = td["joint", "observation"]
    params = list(module.parameters()) + list(head.parameters())

    def update() -> None:
        for p in params:
            p.grad = None
        enhanced, _ = module.coordinate(obs)
        head(enhanced).square().mean().backward()
        if method in ("podt", "apodt"):
            module.predictor_loss(td).backward()
        if method == "apodt":
            module.mix_gradients(obs)

    update()  # warm-up
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        update()
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e3


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", type=int, nargs="+", default=[2, 6, 17, 40])
    ap.add_argument("--batch", type=int, default=4096)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--plot", help="also draw ms per update against n into this PNG")
    args = ap.parse_args(argv)
    res = {name: {} for name in VARIANTS}
    for n in args.agents:
        for name, (method, kwargs) in VARIANTS.items():
            res[name][n] = time_update(method, kwargs, n, args.batch, args.reps)
            print(f"n={n:3d} {name:22s} {res[name][n]:9.1f} ms", flush=True)
    ns = args.agents
    print(
        f"\nms per update (batch {args.batch}, {torch.get_num_threads()} threads, "
        f"median of {args.reps}); in brackets: relative to `none` at the same n"
    )
    print("| method | " + " | ".join(f"n={n}" for n in ns) + " | growth n=6→40 |")
    print("| --- | " + " | ".join("---" for _ in ns) + " | --- |")
    for name in VARIANTS:
        cells = [f"{res[name][n]:.1f} ({res[name][n] / res['none'][n]:.0f}×)" for n in ns]
        growth = f"{res[name][40] / res[name][6]:.1f}×" if 6 in ns and 40 in ns else "–"
        print(f"| {name} | " + " | ".join(cells) + f" | {growth} |")
    if args.plot:
        plot(res, ns, args.plot, f"batch {args.batch}, {torch.get_num_threads()} threads")


def plot(res: dict[str, dict[int, float]], ns: list[int], path: str, setting: str) -> None:
    """ms per update against n, log-log, one line per method (O(n²) pairs: slope 2)."""
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 4), dpi=120)
    ax = fig.add_subplot(1, 1, 1)
    for name in VARIANTS:
        ax.plot(ns, [res[name][n] for n in ns], marker="o", lw=1.3, label=name)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xticks(ns, [str(n) for n in ns])
    ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())  # only the measured n
    ax.set_xlabel("agents n (joints)")
    ax.set_ylabel("ms per update")
    ax.set_title(f"Cost of one update per DoI method ({setting})", fontsize=9)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path)
    print(f"plot: {path}")


if __name__ == "__main__":
    main()
