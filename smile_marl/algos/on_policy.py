"""The on-policy learning rules: PPO, A2C and REINFORCE over TorchRL's losses.

Per iteration: collect ``frames_per_batch`` frames from ``num_envs`` robots with a TorchRL
``Collector`` over the batched env (observations normalised by running statistics pooled over
the robots); scale rewards by the running std of the discounted return; GAE; train the PODT
predictors (``podt``/``apodt``) one epoch; ``epochs`` epochs of minibatches, where A-PODT
mixes the attention parameters' gradients by eq. 5 after each backward pass; fold the batch into
the PODT graph; anneal the learning rate; log; checkpoint atomically. At the end: a
deterministic evaluation (``eval.json``) and a learning curve (``learning_curve.png``).
"""

from __future__ import annotations

import copy
import math
import time
from typing import Any

import numpy as np

__all__ = ["RewardScaler", "evaluate", "minibatch_update", "run_on_policy"]


# -- reward scaling ----------------------------------------------------------------------------
class RewardScaler:
    """Divide rewards by the running std of each robot's discounted return (CleanRL's
    ``NormalizeReward``), with a state dict for checkpoints."""

    def __init__(self, num_envs: int, gamma: float) -> None:
        self.gamma = gamma
        self.returns = np.zeros(num_envs)
        self.count, self.mean, self.m2 = 1e-4, 0.0, 0.0

    def scale(self, reward: np.ndarray, done: np.ndarray) -> np.ndarray:
        """``reward``, ``done``: ``[N, T]`` (time last); returns the scaled rewards."""
        seen = np.empty_like(reward)
        for t in range(reward.shape[1]):
            self.returns = self.returns * self.gamma + reward[:, t]
            seen[:, t] = self.returns
            self.returns[done[:, t]] = 0.0
        batch = seen.ravel()
        n, mean, var = batch.size, batch.mean(), batch.var()
        delta, total = mean - self.mean, self.count + n
        self.mean += delta * n / total
        self.m2 += var * n + delta**2 * self.count * n / total
        self.count = total
        return reward / math.sqrt(self.m2 / self.count + 1e-8)

    def state_dict(self) -> dict[str, Any]:
        return {
            "returns": self.returns.copy(),
            "count": self.count,
            "mean": self.mean,
            "m2": self.m2,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.returns = np.array(state["returns"])
        self.count, self.mean, self.m2 = state["count"], state["mean"], state["m2"]


# -- helpers -----------------------------------------------------------------------------------
_LOSS_STATS = {
    "obj": ("loss_objective", "loss_actor"),
    "crit": ("loss_critic", "loss_value"),
    "ent": ("entropy",),
    "kl": ("kl_approx",),
    "clip": ("clip_fraction",),
}


def _mean(values: list[float]) -> float | None:
    """The mean, or None (an empty CSV cell) for a statistic the loss does not report."""
    finite = [v for v in values if not math.isnan(v)]
    return float(np.mean(finite)) if finite else None


def _explained_variance(value: Any, target: Any) -> float:
    var = float(target.var())
    return float("nan") if var == 0 else 1.0 - float((target - value).var()) / var


def minibatch_update(
    data: Any,
    *,
    loss: Any,
    optim: Any,
    params: list[Any],
    coord: Any,
    s: Any,
    generator: Any,
) -> dict[str, list[float]]:
    """``s.epochs`` epochs over ``data`` (a flat TensorDict of frames with advantages and value
    targets) in minibatches of ``s.minibatch_size``, shuffled by ``generator``: the on-policy
    update of one iteration.

    Each minibatch: one forward of ``loss`` inside ``coord.minibatch_pass()`` (actor and
    critic share the coordination pass), the backward pass of the summed ``loss_*`` terms plus
    ``coord.auxiliary_loss``, ``coord.after_backward`` (A-PODT's eq. 5), gradient clipping of
    ``params`` to ``s.max_grad_norm``, one ``optim`` step: the coordination module's training
    hooks (:class:`~smile_marl.coordination.CoordinationModule`), whatever the method.
    Returns per-minibatch lists: ``obj``, ``crit``, ``ent``, ``kl``, ``clip`` (NaN where the
    loss does not report one) and ``al`` (what ``after_backward`` returned: A-PODT's alignment
    loss).
    """
    import torch

    n = data.shape[0]
    device = data.device if data.device is not None else torch.device("cpu")
    stats: dict[str, list[float]] = {k: [] for k in ("obj", "crit", "ent", "kl", "clip", "al")}
    for _ in range(s.epochs):
        for idx in torch.randperm(n, generator=generator).split(s.minibatch_size):
            mb = data[idx.to(device)]
            with coord.minibatch_pass():  # actor and critic share one coordination pass
                out = loss(mb)
            total = sum(v for k, v in out.items() if k.startswith("loss_"))
            extra = coord.auxiliary_loss(mb)  # A-PODT: eq. 5 in the same backward pass
            if extra is not None:
                total = total + extra
            optim.zero_grad()
            total.backward()
            aligned = coord.after_backward(mb)  # A-PODT: eq. 5's gradient mixing
            if aligned is not None:
                stats["al"].append(aligned)
            torch.nn.utils.clip_grad_norm_(params, s.max_grad_norm)
            optim.step()
            for name, keys in _LOSS_STATS.items():  # PPO, A2C and REINFORCE name them apart
                value = next((out[k] for k in keys if k in out.keys()), None)
                stats[name].append(float("nan") if value is None else float(value.detach()))
    return stats


def run_on_policy(opened: Any, s: Any) -> dict[str, Any]:
    """PPO, A2C or REINFORCE (TorchRL's losses) in the run dir ``opened``."""
    import torch
    from torchrl.collectors import Collector

    from smile_marl.algos.build import base_env, build_modules, make_training_env
    from smile_marl.algos.skeleton import (
        NumpyGlobalRNG,
        PythonRNG,
        RunSkeleton,
        StateHooks,
        TorchGenerator,
        TorchRNG,
        seed_run,
    )
    from smile_marl.coordination import doi_diagnostics
    from smile_marl.torchrl.internals import collector_carrier

    seed_run(s)
    device = torch.device(s.device)

    env = make_training_env(s)
    base = base_env(env)
    G = base.group  # "joint", or "robot" for the single-agent baseline
    mods = build_modules(s, env)
    loss = mods.loss.to(device)
    coord = mods.coordination
    predictor_params = coord.predictor_parameters()
    has_predictor = bool(predictor_params)
    pred_ids = {id(p) for p in predictor_params}
    ppo_params = [p for p in loss.parameters() if id(p) not in pred_ids]
    # fused: one kernel for all parameters instead of a loop over the many small per-agent
    # tensors (~3x cheaper optimiser steps on CPU, the same update rule)
    updater = None
    if s.policy_update is None:
        optim = torch.optim.Adam(ppo_params, lr=s.lr, eps=1e-5, fused=True)
        optimizers, optim_state = [optim], {"optim": optim}
    else:  # the rule's own update (HAPPO's), its optimisers in the checkpoint in optim's place
        actor_params = [p for p in mods.policy.parameters() if id(p) not in pred_ids]
        updater = s.policy_update(
            loss=loss,
            coord=coord,
            actor_params=actor_params,
            critic_params=[p for p in mods.critic.parameters() if id(p) not in pred_ids],
            s=s,
            generator=None,  # set below, once the permutation generator exists
            head=mods.head,
        )
        optimizers, optim_state = updater.optimizers, updater.components
    pred_optim = (
        torch.optim.Adam(predictor_params, lr=s.predictor_lr, fused=True) if has_predictor else None
    )
    collect_policy = mods.policy if device.type == "cpu" else copy.deepcopy(mods.policy).cpu()
    on_ray = s.collector.name == "ray"
    if on_ray:  # workers collect (smile_marl.algos.collectors); the trainer learns
        from smile_marl.algos.collectors import RayCollection

        start = opened.checkpoint["frames"] if opened.checkpoint is not None else 0
        remote = RayCollection(s, env, collect_policy, start_frames=start)
        # the observation statistics live in the trainer; the workers' state is not kept
        collector_state: dict[str, Any] = {"transform": env.transform if env is not base else None}
    else:
        collector = Collector(
            env,
            collect_policy,
            frames_per_batch=s.frames_per_batch,
            total_frames=-1,
            device="cpu",
            storing_device="cpu",
            auto_register_policy_transforms=False,
        )
        collector_state = {
            "collector": collector,
            # after the collector, whose own reset touched the observation statistics
            "transform": env.transform if env is not base else None,
            "engine": StateHooks(base.engine.get_state, base.engine.set_state),
            "carrier": StateHooks(
                lambda: collector_carrier(collector).clone(),
                lambda state: collector_carrier(collector).update(state),
            ),
        }
    scaler = RewardScaler(s.num_envs, s.gamma)
    perm_gen = torch.Generator().manual_seed(s.seed + 1)
    if updater is not None:
        updater.generator = perm_gen
    run = RunSkeleton(
        opened,
        s,
        components={  # loaded in this order on a resume
            "policy": mods.policy,
            "critic": mods.critic,
            "loss": loss,
            **optim_state,
            "pred_optim": pred_optim,
            **collector_state,
            "scaler": scaler,
            "torch_rng": TorchRNG(),
            "perm_rng": TorchGenerator(perm_gen),
            "numpy_rng": NumpyGlobalRNG(),
            "python_rng": PythonRNG(),
        },
        evaluate=lambda frames: evaluate(mods.policy, env, s, frames=frames),
    )
    if run.resumed and collect_policy is not mods.policy:
        collect_policy.load_state_dict(mods.policy.state_dict())

    batches = None if on_ray else iter(collector)
    last_return: float | None = None
    for it in range(run.iteration, s.iterations):
        t0 = time.perf_counter()
        batch = remote.next_batch() if on_ray else next(batches)  # [N, T]
        t_collect = time.perf_counter() - t0
        done = batch["next", "done"][..., 0]
        ended = batch["next", "episode_return"][..., 0][done]
        lengths = batch["next", "episode_length"][..., 0][done]
        doi_stats = doi_diagnostics(batch[G, "doi"])

        t1 = time.perf_counter()
        reward = batch["next", G, "reward"]
        if s.scale_rewards:
            team = reward[..., 0, 0].numpy().astype(np.float64)
            scaled = scaler.scale(team, done.numpy())
            batch["next", G, "reward"] = torch.from_numpy(scaled.astype(np.float32))[
                ..., None, None
            ].expand_as(reward)
        batch = batch.to(device)
        with torch.no_grad():
            loss.value_estimator(
                batch,
                params=loss.critic_network_params,
                target_params=loss.target_critic_network_params,
            )
        ev = _explained_variance(batch[G, "state_value"], batch[G, "value_target"])
        data = batch.reshape(-1)
        n = data.shape[0]
        pred_error = float("nan")
        if has_predictor:
            errs = []
            for idx in torch.randperm(n, generator=perm_gen).split(s.minibatch_size):
                mb = data[idx.to(device)]
                pred_optim.zero_grad()
                lp = coord.predictor_loss(mb)
                lp.backward()
                pred_optim.step()
                errs.append(float(lp.detach()))
            pred_error = float(np.mean(errs))
        if s.anneal_lr:
            for opt in optimizers:
                for group in opt.param_groups:
                    group["lr"] = s.lr * (1.0 - it / s.iterations)
        if updater is None:
            stats = minibatch_update(
                data,
                loss=loss,
                optim=optim,
                params=ppo_params,
                coord=coord,
                s=s,
                generator=perm_gen,
            )
        else:
            stats = updater(data)
        coord.after_update(data)  # PODT's running DoI, after the update (PPO's ratio used the
        # collecting graph)
        if collect_policy is not mods.policy:
            collect_policy.load_state_dict(mods.policy.state_dict())
        t_update = time.perf_counter() - t1
        seconds = time.perf_counter() - t0

        if len(ended):
            last_return = float(ended.float().mean())
        sps = batch.numel() / (time.perf_counter() - t0)
        run.end_iteration(
            {
                "charts/episodic_return": float(ended.float().mean()) if len(ended) else None,
                "charts/episodic_length": float(lengths.float().mean()) if len(ended) else None,
                "charts/episodes": len(ended),
                "charts/SPS": sps,
                "charts/learning_rate": optimizers[0].param_groups[0]["lr"],
                "losses/policy_loss": _mean(stats["obj"]),
                "losses/value_loss": _mean(stats["crit"]),
                "losses/entropy": _mean(stats["ent"]),
                "losses/approx_kl": _mean(stats["kl"]),
                "losses/clipfrac": _mean(stats["clip"]),
                "losses/explained_variance": ev,
                "doi/row_entropy": doi_stats["row_entropy"],
                "doi/off_diagonal_mass": doi_stats["off_diagonal_mass"],
                "doi/links": doi_stats["links"],
                "doi/prediction_error": pred_error if has_predictor else None,
                "doi/alignment_loss": float(np.mean(stats["al"])) if stats["al"] else None,
                "time/collect": t_collect,
                "time/update": t_update,
                **coord.metric_values(),  # the method's own (doi/<method>/…)
            },
            frames=run.frames + batch.numel(),
            seconds=seconds,
            last=it + 1 == s.iterations,
            sps=sps,
            last_return=last_return,
            iterations=s.iterations,
        )
    if on_ray:
        remote.close()
    else:
        collector.shutdown()
    return run.finish()


def evaluate(policy: Any, train_env: Any, s: Any, *, frames: int) -> dict[str, Any]:
    """Deterministic (mean-action) returns of ``s.eval_episodes`` fresh episodes (env seeds
    ``s.seed + 10000 + k``; :mod:`smile_marl.algos.evaluation`)."""
    from torchrl.envs import TransformedEnv

    from smile_marl.algos.episodes import summary
    from smile_marl.algos.evaluation import (
        EVAL_SEED_OFFSET,
        deterministic_returns,
        evaluation_env,
    )

    frozen = train_env.transform.frozen_copy() if isinstance(train_env, TransformedEnv) else None
    env = evaluation_env(
        s, episodes=s.eval_episodes, seed=s.seed + EVAL_SEED_OFFSET, transform=frozen
    )
    returns = deterministic_returns(copy.deepcopy(policy).cpu(), env, max_cycles=s.max_cycles)
    method = s.method if s.view == "joints" else s.loss  # robot view: ppo, a2c, reinforce
    return summary(s, method, returns, frames=frames)
