"""Training throughput: smile-train (A-PODT, HalfCheetah) against TorchRL single-agent PPO.

Back to back in one process, frames per second of the whole loop (collection + update):

* **reference**: TorchRL PPO on Gymnasium ``HalfCheetah-v5`` (``GymEnv`` + ``VecNorm``), the
  standard MuJoCo settings: 2048 frames per batch, 10 epochs, minibatch 64, 64×64 tanh actor and
  critic, ``ClipPPOLoss``, GAE(0.99, 0.95);
* **smile-train** with its default configuration (A-PODT, 16 robots, 4096 frames per batch,
  10 epochs, minibatch 512), read from the run's ``metrics.csv`` (training time only, no
  evaluation).

Each runs ``--iterations`` iterations after one warm-up iteration. Prints frames/s, the ratio,
and where smile-train's time goes (collection vs update).

    python benchmarks/training_speed.py [--iterations 5] [--doi apodt] [--variant 'k=v …']
"""

from __future__ import annotations

import argparse
import csv
import tempfile
import time
import warnings
from pathlib import Path

warnings.filterwarnings("ignore")


def reference_fps(iterations: int) -> float:
    import torch
    from tensordict.nn import NormalParamExtractor, TensorDictModule
    from torch import nn
    from torchrl.collectors import Collector
    from torchrl.envs import Compose, DoubleToFloat, GymEnv, TransformedEnv, VecNorm
    from torchrl.modules import ProbabilisticActor, TanhNormal, ValueOperator
    from torchrl.objectives import ClipPPOLoss
    from torchrl.objectives.value import GAE

    torch.manual_seed(0)
    env = TransformedEnv(
        GymEnv("HalfCheetah-v5"),
        Compose(DoubleToFloat(), VecNorm(in_keys=["observation"], decay=0.99999, eps=1e-2)),
    )
    obs, act = 17, 6

    def mlp(out: int) -> nn.Module:
        return nn.Sequential(
            nn.Linear(obs, 64), nn.Tanh(), nn.Linear(64, 64), nn.Tanh(), nn.Linear(64, out)
        )

    actor = ProbabilisticActor(
        TensorDictModule(
            nn.Sequential(mlp(2 * act), NormalParamExtractor()),
            in_keys=["observation"],
            out_keys=["loc", "scale"],
        ),
        in_keys=["loc", "scale"],
        distribution_class=TanhNormal,
        distribution_kwargs={"low": -1.0, "high": 1.0},
        return_log_prob=True,
        spec=env.action_spec,
    )
    critic = ValueOperator(mlp(1), in_keys=["observation"])
    loss = ClipPPOLoss(
        actor,
        critic,
        clip_epsilon=0.2,
        entropy_coeff=0.0,
        critic_coeff=0.5,
        normalize_advantage=True,
    )
    gae = GAE(gamma=0.99, lmbda=0.95, value_network=critic, average_gae=False)
    optim = torch.optim.Adam(loss.parameters(), lr=3e-4)
    collector = Collector(env, actor, frames_per_batch=2048, total_frames=-1)
    it = iter(collector)

    def one_iteration() -> None:
        data = next(it)
        with torch.no_grad():
            gae(data)
        flat = data.reshape(-1)
        for _ in range(10):
            for idx in torch.randperm(flat.shape[0]).split(64):
                out = loss(flat[idx])
                total = out["loss_objective"] + out["loss_critic"] + out["loss_entropy"]
                optim.zero_grad()
                total.backward()
                nn.utils.clip_grad_norm_(loss.parameters(), 0.5)
                optim.step()

    one_iteration()  # warm-up
    t0 = time.perf_counter()
    for _ in range(iterations):
        one_iteration()
    fps = iterations * 2048 / (time.perf_counter() - t0)
    collector.shutdown()
    return fps


def smile_fps(
    iterations: int, doi: str, overrides: tuple[str, ...] = ()
) -> tuple[float, float, float]:
    from hydra import compose, initialize_config_dir

    from smile_marl.algos.train import CONFIG_DIR, run

    with tempfile.TemporaryDirectory() as tmp:
        with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
            cfg = compose(
                "config",
                overrides=[
                    f"doi={doi}",
                    f"total_frames={(iterations + 1) * 4096}",
                    f"run_dir={tmp}/run",
                    "logger=none",
                    "algo.eval.episodes=1",
                    "env.max_cycles=10",
                    *overrides,
                ],
            )
        run(cfg)
        with open(Path(tmp) / "run" / "metrics.csv", newline="") as f:
            rows = list(csv.DictReader(f))[1:]  # drop the warm-up iteration
    frames = 4096 * len(rows)
    seconds = sum(float(r["time/collect"]) + float(r["time/update"]) for r in rows)
    collect = sum(float(r["time/collect"]) for r in rows) / seconds
    return frames / seconds, collect, 1 - collect


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=5)
    ap.add_argument("--doi", default="apodt")
    ap.add_argument(
        "--variant",
        action="append",
        default=[],
        metavar="OVERRIDES",
        help="also time smile-train with these space-separated overrides (repeatable), e.g. "
        "--variant 'algo.epochs=5 algo.num_envs=64'",
    )
    args = ap.parse_args(argv)
    ref = reference_fps(args.iterations)
    rows = [("", *smile_fps(args.iterations, args.doi))]
    for v in args.variant:
        rows.append((v, *smile_fps(args.iterations, args.doi, tuple(v.split()))))
    print("| loop | frames/s | ratio | collection | update |")
    print("| --- | --- | --- | --- | --- |")
    print(f"| TorchRL single-agent PPO, HalfCheetah-v5 (reference) | {ref:,.0f} | 1.00× | | |")
    for v, fps, collect, update in rows:
        print(
            f"| smile-train doi={args.doi} {v}, smile/HalfCheetahJoints-v0 | {fps:,.0f} | "
            f"{fps / ref:.2f}× | {collect:.0%} | {update:.0%} |"
        )


if __name__ == "__main__":
    main()
