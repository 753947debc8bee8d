"""The GPU path's short check: the same tiny ``smile-train`` run with the update on CUDA and on CPU.

Runs A-PODT on HalfCheetah for ``--iterations`` iterations twice, ``device=cuda`` then
``device=cpu`` (collection is on CPU in both), and checks that

* the CUDA run finishes and writes its ``metrics.csv``, ``checkpoint.pt`` and ``eval.json``;
* its first iteration matches the CPU run's: the same frames and episode statistics (the first
  batch is collected before any update), and losses, averaged over the iteration's 80 minibatch
  steps, within ``--rtol`` (the update's arithmetic differs between devices, so the steps drift
  apart a little, and later iterations more);
* ``resume=true`` on the finished CUDA run loads its checkpoint (models and optimisers saved
  from CUDA) and evaluates again. Resuming mid-run is tested on CPU.

It prints both runs' frames/s and each compared metric, and exits non-zero on a failed check.
CI has no GPU; run this where one is::

    python benchmarks/gpu_check.py [--iterations 3] [--rtol 0.05]
    python benchmarks/gpu_check.py --device cpu   # the script's own self-test, CPU against CPU
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import tempfile
import warnings
from pathlib import Path

warnings.filterwarnings("ignore")

FRAMES_PER_BATCH = 4096
COMPARED = (
    "frames",
    "charts/episodes",
    "losses/policy_loss",
    "losses/value_loss",
    "losses/approx_kl",
    "doi/prediction_error",
)


def _train(run_dir: Path, device: str, frames: int, *, resume: bool = False) -> list[dict]:
    from hydra import compose, initialize_config_dir

    from smile_marl.algos.train import CONFIG_DIR, run

    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
        cfg = compose(
            "config",
            overrides=[
                "doi=apodt",
                f"device={device}",
                f"total_frames={frames}",
                f"run_dir={run_dir}",
                f"resume={'true' if resume else 'false'}",
                "logger=csv",
                "algo.eval.episodes=2",
                "algo.checkpoint_every=1",
            ],
        )
    run(cfg)
    with open(run_dir / "metrics.csv", newline="") as f:
        return list(csv.DictReader(f))


def _close(a: str, b: str, rtol: float) -> bool:
    if a == b:
        return True
    x, y = float(a), float(b)
    return math.isclose(x, y, rel_tol=rtol, abs_tol=1e-6)


def main(argv: list[str] | None = None) -> int:
    import torch

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=3)
    ap.add_argument("--rtol", type=float, default=0.05)
    ap.add_argument("--device", default="cuda", help="the device under test (default cuda)")
    args = ap.parse_args(argv)
    if args.device == "cuda" and not torch.cuda.is_available():
        print("gpu_check: no CUDA device here; nothing to check (CI covers the CPU path)")
        return 2
    frames = args.iterations * FRAMES_PER_BATCH
    failures: list[str] = []
    with tempfile.TemporaryDirectory() as tmp:
        gpu = _train(Path(tmp) / "gpu", args.device, frames)
        if len(gpu) != args.iterations:
            failures.append(f"the {args.device} run logged {len(gpu)} of {args.iterations} rows")
        try:
            _train(Path(tmp) / "gpu", args.device, frames, resume=True)
        except Exception as err:  # noqa: BLE001 - report any failure to load the checkpoint
            failures.append(f"resume=true on the {args.device} run failed: {err!r}")
        cpu = _train(Path(tmp) / "cpu", "cpu", frames)
        for name in ("metrics.csv", "checkpoint.pt", "eval.json"):
            if not (Path(tmp) / "gpu" / name).is_file():
                failures.append(f"the {args.device} run wrote no {name}")
        ev = json.loads((Path(tmp) / "gpu" / "eval.json").read_text())
        print(f"{args.device} run: {len(gpu)} iterations, eval {ev['mean']:.1f}")
        first_gpu, first_cpu = gpu[0], cpu[0]
        print("| metric (iteration 1) | " + args.device + " | cpu | ok |")
        print("| --- | --- | --- | --- |")
        for key in COMPARED:
            a, b = first_gpu.get(key, ""), first_cpu.get(key, "")
            ok = _close(a, b, args.rtol) if a and b else a == b
            print(f"| {key} | {a} | {b} | {'yes' if ok else 'NO'} |")
            if not ok:
                failures.append(f"iteration 1 {key}: {a} on {args.device}, {b} on cpu")
        for label, rows in ((args.device, gpu), ("cpu", cpu)):
            sps = sorted(float(r["charts/SPS"]) for r in rows[1:]) or [float("nan")]
            print(f"{label}: median frames/s after the first iteration {sps[len(sps) // 2]:,.0f}")
    for f in failures:
        print(f"FAILED: {f}")
    print("gpu_check: ok" if not failures else f"gpu_check: {len(failures)} failure(s)")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
