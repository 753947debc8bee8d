"""Wall time of the same small grid (4 runs) through the local process pool and the Ray launcher.

Both launchers run the same 4 tiny Hopper runs (2 methods × 2 seeds) with 1 thread each, 2 at a
time (``--jobs 2``; a local Ray of 2 CPUs, ``--cpus-per-run 1``), into fresh roots, in turns for
``--rounds`` rounds. The Ray time includes starting and stopping the local Ray (what
``smile-grid run --launcher ray`` without ``--address`` costs); its start-up is also reported
alone. Prints the medians and the paired ratio (Ray / local).

    python benchmarks/grid_launchers.py [--frames 8192] [--rounds 3]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
import warnings
from pathlib import Path

warnings.filterwarnings("ignore")

TINY = ["algo.num_envs=4", "algo.frames_per_batch=512", "algo.minibatch_size=256",
        "algo.epochs=2", "algo.eval.episodes=2", "algo.checkpoint_every=4",
        "env.max_cycles=200"]  # fmt: skip


def _runs(root: Path, frames: int) -> list:
    from smile_marl.experiments import grid as G

    mfile = root / "methods.yml"
    mfile.write_text("ippo:\n  overrides: [doi=none, " + ", ".join(TINY) + "]\n"
                     "podt:\n  overrides: [doi=podt, " + ", ".join(TINY) + "]\n")  # fmt: skip
    gfile = root / "grid.yml"
    gfile.write_text(f"root: {root / 'runs'}\nframes: {frames}\nenvs: [hopper]\n"
                     "methods: [ippo, podt]\nseeds: [0, 1]\n")  # fmt: skip
    return G.plan(G.load_grid(gfile), G.load_methods(mfile))


def main(argv: list[str] | None = None) -> None:
    import ray

    from smile_marl.experiments import grid as G
    from smile_marl.experiments.ray_launcher import run_grid_ray

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=8192)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    local, on_ray, start = [], [], []
    quiet = lambda s: None  # noqa: E731
    for _ in range(args.rounds):
        with tempfile.TemporaryDirectory() as tmp:
            runs = _runs(Path(tmp), args.frames)
            t0 = time.perf_counter()
            assert set(G.run_grid(runs, jobs=2, threads=1, log=quiet).values()) == {"done"}
            local.append(time.perf_counter() - t0)
        with tempfile.TemporaryDirectory() as tmp:
            runs = _runs(Path(tmp), args.frames)
            t0 = time.perf_counter()
            ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
            start.append(time.perf_counter() - t0)
            try:
                assert set(run_grid_ray(runs, log=quiet).values()) == {"done"}
            finally:
                ray.shutdown()
            on_ray.append(time.perf_counter() - t0)
    ratios = [r / lo for r, lo in zip(on_ray, local)]
    print(f"4 runs of {args.frames:,} frames (Hopper, 1 thread each, 2 at a time); "
          f"medians of {args.rounds} rounds")  # fmt: skip
    print("| launcher | wall time (s) | ratio to local (paired) |")
    print("| --- | --- | --- |")
    print(f"| local pool (--jobs 2) | {statistics.median(local):.1f} | 1.00× |")
    print(f"| Ray (local, 2 CPUs, --cpus-per-run 1), incl. Ray start/stop | "
          f"{statistics.median(on_ray):.1f} | {statistics.median(ratios):.2f}× |")  # fmt: skip
    print(f"| of which ray.init | {statistics.median(start):.1f} | |")


if __name__ == "__main__":
    main()
