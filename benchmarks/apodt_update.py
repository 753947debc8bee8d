"""Cost of one A-PODT minibatch update: eq. 5 in two passes (mix_gradients) against one pass
(the loss's own attention, one backward), and one pass with the actor's and the critic's shared
coordination forward (``shared_forward``), side by side on the same minibatch.

    python benchmarks/apodt_update.py [--minibatch 512] [--rounds 7] [--threads 2]
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from update_breakdown import median_ms, setup  # the sibling benchmark's helpers


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--minibatch", type=int, default=512)
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    # the decentralised critic reads ŝ_i too: what the shared forward saves a pass of
    s, mods, mb = setup(
        ["doi=apodt", "algo.model.critic=decentralized"], args.minibatch, args.threads
    )
    coord, loss = mods.coordination, mods.loss

    def total(out: Mapping[str, torch.Tensor]) -> torch.Tensor:
        return sum(v for k, v in out.items() if k.startswith("loss_"))

    def two_pass() -> None:
        loss.zero_grad()
        total(loss(mb)).backward()
        coord.mix_gradients(mb)

    def one_pass() -> None:
        loss.zero_grad()
        with coord.capture_attention() as cap:
            t = total(loss(mb))
        (t + coord.single_pass_coefficient * coord.single_pass_alignment(cap[0], mb)).backward()
        coord.finish_single_pass()

    def one_pass_shared() -> None:
        with coord.shared_forward():
            one_pass()

    res = median_ms(
        {
            "two passes (mix_gradients)": two_pass,
            "one pass": one_pass,
            "one pass, shared forward": one_pass_shared,
        },
        args.rounds,
    )
    base = res["two passes (mix_gradients)"]
    print(
        f"A-PODT minibatch update, HalfCheetah, minibatch {mb.numel()}, decentralised critic, "
        f"target={s.doi_kwargs['target']}, {args.threads} threads; median of {args.rounds} rounds"
    )
    print("| procedure | ms per minibatch update | ratio |\n| --- | --- | --- |")
    for name, v in res.items():
        print(f"| {name} | {v:.1f} | {v / base:.2f}× |")


if __name__ == "__main__":
    main()
