"""Eq. 5's two gradients side by side: how large the alignment gradient is next to the policy's.

A-PODT gives the attention parameters ``(1 − τ)·∂L_policy/∂θ + τ·∂loss_{a→p}/∂θ``. τ weighs the
two only if they are of comparable size; under Adam, whichever is larger sets the direction. This
script builds smile-train's default modules (or a checkpoint's, ``--checkpoint``), collects one
batch on HalfCheetah, and prints, over the minibatches of one epoch, the median norms of the two
gradients on the attention parameters and their ratio, for each alignment target.

    python benchmarks/apodt_gradient_scale.py [--checkpoint runs/grid/…/checkpoint.pt] [k=v …]
"""

from __future__ import annotations

import argparse
import statistics
import warnings

warnings.filterwarnings("ignore")


def main(argv: list[str] | None = None) -> None:
    import torch
    from hydra import compose, initialize_config_dir
    from torchrl.collectors import Collector

    from smile_marl.algos.build import build_modules, make_training_env
    from smile_marl.algos.config import derive
    from smile_marl.algos.train import CONFIG_DIR

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--checkpoint", default=None, help="a smile-train checkpoint (doi=apodt)")
    ap.add_argument(
        "overrides", nargs="*", help="smile-train overrides, e.g. doi.kwargs.support=dense"
    )
    args = ap.parse_args(argv)
    torch.manual_seed(0)
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
        cfg = compose(config_name="config", overrides=["doi=apodt", *args.overrides])
    s = derive(cfg)
    env = make_training_env(s, seed=0)  # what smile-train trains with
    mods = build_modules(s, env)
    if args.checkpoint:
        ck = torch.load(args.checkpoint, weights_only=False)
        mods.policy.load_state_dict(ck["policy"])
        mods.critic.load_state_dict(ck["critic"])
        mods.loss.load_state_dict(ck["loss"])
        env.transform.load_state_dict(ck["transform"])
    coord, loss = mods.coordination, mods.loss
    collector = Collector(
        env, mods.policy, frames_per_batch=s.frames_per_batch, total_frames=-1, device="cpu"
    )
    batch = next(iter(collector))
    collector.shutdown()
    with torch.no_grad():
        loss.value_estimator(batch, params=loss.critic_network_params,
                             target_params=loss.target_critic_network_params)  # fmt: skip
    data = batch.reshape(-1)
    params = coord.attention_parameters()
    targets = {
        "transition": coord.transition_target,
        "running": lambda _: coord.podt.target_graph(),
    }
    norms: dict[str, list[float]] = {"policy": [], **{k: [] for k in targets}}
    for idx in torch.randperm(data.shape[0]).split(s.minibatch_size):
        mb = data[idx]
        out = loss(mb)
        total = sum(v for k, v in out.items() if k.startswith("loss_"))
        g = torch.autograd.grad(total, params, allow_unused=True)
        norms["policy"].append(float(torch.sqrt(sum((x**2).sum() for x in g if x is not None))))
        for name, target in targets.items():
            _, w_a = coord.coordinate(mb.get(coord.in_keys[0]))
            align = coord.alignment_loss(w_a, target(mb))
            g = torch.autograd.grad(align, params, allow_unused=True)
            norms[name].append(float(torch.sqrt(sum((x**2).sum() for x in g if x is not None))))
    pol = statistics.median(norms["policy"])
    print(f"attention parameters, median gradient norm over {len(norms['policy'])} minibatches")
    print("| gradient | norm | ratio to the policy gradient |")
    print("| --- | --- | --- |")
    print(f"| ∂L_policy/∂θ (PPO actor + critic losses) | {pol:.3g} | 1 |")
    for name in targets:
        v = statistics.median(norms[name])
        print(f"| ∂loss_a→p/∂θ, target={name} | {v:.3g} | {v / pol:.3g} |")


if __name__ == "__main__":
    main()
