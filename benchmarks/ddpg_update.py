"""Cost of one DDPG update (the grid's DDPG budget): smile_marl's ``DDPGLearner.update`` (TorchRL
``DDPGLoss``, fused Adam, ``SoftUpdate``) against the same update written in plain PyTorch
(CleanRL's ``ddpg_continuous_action`` loop body), side by side on the same batches.

    python benchmarks/ddpg_update.py [--env halfcheetah] [--threads 1] [--rounds 15]

The grid runs DDPG with one update per frame, so the update's cost bounds its frames/s; the last
lines turn the measured time into hours for the grid's 12 DDPG runs at 300k and at 1M frames
(2 runs side by side, one thread each, as ``smile-grid run --jobs 2`` runs them; the simulator's
own time, a few percent, left out).
"""

from __future__ import annotations

import argparse
import copy
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from update_breakdown import median_ms  # the sibling benchmark's helper

DIMS = {"halfcheetah": (17, 6), "hopper": (11, 3), "walker2d": (17, 6), "swimmer": (8, 2)}


def main() -> None:
    from tensordict import TensorDict

    from smile_marl.algos.ddpg import DDPGLearner
    from smile_marl.algos.rule_configs import DDPGSettings

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", choices=sorted(DIMS), default="halfcheetah")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--batch", type=int, default=256)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    S, A = DIMS[args.env]
    B, gamma, tau = args.batch, 0.99, 0.005
    d = DDPGSettings(batch_size=B, learning_starts=0, polyak_tau=tau, hidden=[256, 256])
    torch.manual_seed(0)
    learner = DDPGLearner(S, A, -torch.ones(A), torch.ones(A), d, gamma=gamma)

    # the reference: the same networks and rule, plain PyTorch
    actor, critic = copy.deepcopy(learner.actor), copy.deepcopy(learner.critic)
    actor_t, critic_t = copy.deepcopy(actor), copy.deepcopy(critic)
    a_opt = torch.optim.Adam(actor.parameters(), lr=3e-4, fused=True)
    c_opt = torch.optim.Adam(critic.parameters(), lr=3e-4, fused=True)
    src = [*actor.parameters(), *critic.parameters()]
    dst = [*actor_t.parameters(), *critic_t.parameters()]

    gen = torch.Generator().manual_seed(1)
    pool = [
        TensorDict(
            {
                "observation": torch.randn(B, S, generator=gen),
                "action": torch.rand(B, A, generator=gen) * 2 - 1,
                ("next", "observation"): torch.randn(B, S, generator=gen),
                ("next", "reward"): torch.randn(B, 1, generator=gen),
                ("next", "terminated"): torch.zeros(B, 1, dtype=torch.bool),
                ("next", "done"): torch.zeros(B, 1, dtype=torch.bool),
            },
            batch_size=[B],
        )
        for _ in range(8)
    ]
    step = {"torchrl": 0, "plain": 0}

    def torchrl_update() -> None:
        step["torchrl"] += 1
        learner.update(pool[step["torchrl"] % len(pool)].clone(False))

    def plain_update() -> None:
        step["plain"] += 1
        b = pool[step["plain"] % len(pool)]
        obs, act, nobs = b["observation"], b["action"], b["next", "observation"]
        alive = (~b["next", "terminated"]).float()
        with torch.no_grad():
            y = b["next", "reward"] + gamma * alive * critic_t(nobs, actor_t(nobs))
        value_loss = (critic(obs, act) - y).pow(2).mean()
        c_opt.zero_grad()
        value_loss.backward()
        c_opt.step()
        actor_loss = -critic(obs, actor(obs)).mean()
        a_opt.zero_grad()
        actor_loss.backward()
        a_opt.step()
        with torch.no_grad():
            torch._foreach_lerp_(dst, src, tau)
        float(actor_loss), float(value_loss)  # the logged scalars, as the learner returns them

    ms = median_ms({"torchrl": torchrl_update, "plain": plain_update}, args.rounds)
    print(
        f"DDPG update, {args.env} (S={S}, A={A}), batch {B}, 256x256 MLPs, threads {args.threads}"
    )
    print(f"{'update':<34} {'ms (median)':>12} {'ratio':>7}")
    print(f"{'DDPGLearner.update (TorchRL)':<34} {ms['torchrl']:>12.2f} {1.0:>7.2f}")
    ratio = ms["plain"] / ms["torchrl"]
    print(f"{'plain PyTorch (CleanRL loop)':<34} {ms['plain']:>12.2f} {ratio:>7.2f}")
    fps = 1e3 / ms["torchrl"]
    print(f"one update per frame: at most {fps:.0f} frames/s per run")
    for frames in (300_000, 1_000_000):
        hours = 12 * frames / fps / 2 / 3600
        print(f"12 runs x {frames // 1000}k frames, 2 side by side: {hours:.1f} h")


if __name__ == "__main__":
    main()
