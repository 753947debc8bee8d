"""Where one PPO minibatch update goes: smile-train's update for several ``doi`` settings side by
side, and parts of the default's (the loss's forward, eq. 5's per-transition target, the
minibatch indexing), each on a minibatch from a short rollout of its own env and modules.

    python benchmarks/update_breakdown.py [--minibatch 512] [--rounds 15] [--threads 2]
        [--variant 'doi=attention' …]

Each update is the trainer's own function, :func:`smile_marl.algos.on_policy.minibatch_update`
(one minibatch, one epoch: forward, backward with the DoI method's hooks, eq. 5 for A-PODT,
gradient clipping and the optimiser step). Medians over ``--rounds`` rounds of 10, the variants
interleaved in each round.
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the benchmark imports the torch stack lazily
    from tensordict import TensorDictBase

    from smile_marl.algos.config import OnPolicySettings

warnings.filterwarnings("ignore")

DEFAULT_VARIANTS = [
    "doi=attention algo.model.critic=centralized",
    "doi=none algo.model.critic=centralized",
]


def setup(overrides: list[str], minibatch: int, threads: int) -> tuple:
    """``(settings, modules, minibatch)`` of ``smile-train`` with ``overrides``: a short rollout
    of its own env through its policy, with GAE's targets, flattened to ``minibatch`` frames."""
    import torch
    from hydra import compose, initialize_config_dir

    from smile_marl.algos.build import build_modules, make_batched_env
    from smile_marl.algos.config import derive
    from smile_marl.algos.train import CONFIG_DIR

    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
        s = derive(compose("config", overrides=[f"threads={threads}", *overrides]))
    torch.manual_seed(0)
    env = make_batched_env(s, num_envs=max(1, minibatch // 16), seed=0)
    mods = build_modules(s, env)
    with torch.no_grad():
        data = env.rollout(16, mods.policy, break_when_any_done=False)
        mods.loss.value_estimator(
            data,
            params=mods.loss.critic_network_params,
            target_params=mods.loss.target_critic_network_params,
        )
    return s, mods, data.reshape(-1)


def _update(s: OnPolicySettings, mods: Any, mb: TensorDictBase) -> Callable[[], None]:
    """One minibatch update exactly as the trainer makes it: the trainer's own
    :func:`~smile_marl.algos.on_policy.minibatch_update` (forward, backward with the DoI
    method's hooks, eq. 5 for A-PODT, clipping, the optimiser step) over ``mb`` as one
    minibatch of one epoch."""
    import dataclasses

    import torch

    from smile_marl.algos.on_policy import minibatch_update

    one = dataclasses.replace(s, epochs=1, minibatch_size=mb.shape[0])
    coord, loss = mods.coordination, mods.loss
    predictors = {id(p) for p in coord.predictor_parameters()}
    params = [p for p in loss.parameters() if id(p) not in predictors]
    optim = torch.optim.Adam(params, lr=s.lr, eps=1e-5, fused=True)
    gen = torch.Generator().manual_seed(0)

    def run() -> None:
        minibatch_update(mb, loss=loss, optim=optim, params=params, coord=coord, s=one,
                         generator=gen)  # fmt: skip

    return run


def median_ms(fns: dict[str, Callable[[], None]], rounds: int) -> dict[str, float]:
    """Median ms per call of each function over ``rounds`` rounds of 10 calls, interleaved."""
    for f in fns.values():
        f()  # warm up
    times: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(rounds):
        for name, f in fns.items():
            t0 = time.perf_counter()
            for _ in range(10):
                f()
            times[name].append((time.perf_counter() - t0) / 10 * 1e3)
    return {k: statistics.median(v) for k, v in times.items()}


def main(argv: list[str] | None = None) -> None:
    import torch

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minibatch", type=int, default=512)
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--variant", action="append", default=None, help="smile-train overrides")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    variants = [""] + (args.variant if args.variant is not None else DEFAULT_VARIANTS)
    setups = {v: setup(v.split(), args.minibatch, args.threads) for v in variants}
    updates = {f"update, {v or 'defaults'}": _update(*setups[v]) for v in variants}
    s, mods, mb = setups[""]
    coord, loss = mods.coordination, mods.loss
    parts: dict[str, Callable[[], None]] = {}

    def forward() -> None:
        with coord.shared_forward():
            loss(mb)

    parts["defaults: the loss's forward"] = forward
    if s.method == "apodt" and coord.config.target == "transition":
        parts["defaults: eq. 5's per-transition target"] = lambda: coord.transition_target(mb)
    perm = torch.randperm(mb.shape[0])
    parts["defaults: minibatch indexing"] = lambda: mb[perm]
    res = median_ms({**updates, **parts}, args.rounds)
    base = res["update, defaults"]
    print(
        f"PPO minibatch update, {s.env_id}, minibatch {mb.shape[0]}, {args.threads} threads; "
        f"median of {args.rounds} rounds of 10"
    )
    print("| what | ms | share of the default update |\n| --- | --- | --- |")
    for name, v in res.items():
        print(f"| {name} | {v:.2f} | {v / base:.2f} |")


if __name__ == "__main__":
    main()
