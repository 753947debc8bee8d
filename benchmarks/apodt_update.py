"""Cost of one A-PODT minibatch update: eq. 5 in two passes (mix_gradients) against one pass
(the loss's own attention, one backward), and one pass with the actor's and the critic's shared
coordination forward (``shared_forward``), side by side on the same minibatch.

    python benchmarks/apodt_update.py [--minibatch 512] [--rounds 7]
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch
from hydra import compose, initialize_config_dir

from smile_marl.algos.build import build_modules, make_batched_env
from smile_marl.algos.config import derive
from smile_marl.algos.train import CONFIG_DIR


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--minibatch", type=int, default=512)
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--reps", type=int, default=10)
    args = ap.parse_args()
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
        s = derive(compose("config", overrides=["doi=apodt"]))
    torch.set_num_threads(s.threads)
    env = make_batched_env(s, num_envs=args.minibatch // 16, seed=0)
    mods = build_modules(s, env)
    with torch.no_grad():
        data = env.rollout(16, mods.policy, break_when_any_done=False)
        mods.loss.value_estimator(
            data,
            params=mods.loss.critic_network_params,
            target_params=mods.loss.target_critic_network_params,
        )
    mb = data.reshape(-1)
    coord, loss = mods.coordination, mods.loss

    def total(out):
        return sum(v for k, v in out.items() if k.startswith("loss_"))

    def two_pass():
        loss.zero_grad()
        total(loss(mb)).backward()
        coord.mix_gradients(mb)

    def one_pass():
        loss.zero_grad()
        with coord.capture_attention() as cap:
            t = total(loss(mb))
        (t + coord.single_pass_coefficient * coord.single_pass_alignment(cap[0], mb)).backward()
        coord.finish_single_pass()

    def one_pass_shared():
        with coord.shared_forward():
            one_pass()

    procs = (two_pass, one_pass, one_pass_shared)
    times = {"two passes (mix_gradients)": [], "one pass": [], "one pass, shared forward": []}
    for f in procs:
        f()  # warm up
    for _ in range(args.rounds):
        for name, f in zip(times, procs):
            t0 = time.perf_counter()
            for _ in range(args.reps):
                f()
            times[name].append((time.perf_counter() - t0) / args.reps * 1e3)
    base = statistics.median(times["two passes (mix_gradients)"])
    print(
        f"A-PODT minibatch update, HalfCheetah, minibatch {mb.numel()}, "
        f"target={s.doi_kwargs['target']}, {s.threads} threads; median of {args.rounds} rounds"
    )
    print("| procedure | ms per minibatch update | ratio |\n| --- | --- | --- |")
    for name, v in times.items():
        print(f"| {name} | {statistics.median(v):.1f} | {statistics.median(v) / base:.2f}× |")


if __name__ == "__main__":
    main()
