"""``smile-train``: multi-agent PPO on a joint-agent robot with a coordination graph (Hydra).

    smile-train                                   # A-PODT on smile/HalfCheetahJoints-v0
    smile-train env=hopper doi=none seed=3 total_frames=1000000
    smile-train run_dir=runs/x resume=true        # continue a killed run to total_frames
    smile-train --cfg job                         # print the composed config

Per iteration: collect ``frames_per_batch`` frames from ``num_envs`` robots with a TorchRL
``Collector`` over the batched env (observations normalised by running statistics pooled over
the robots); scale rewards by the running std of the discounted return; GAE; train the PODT
predictors (``podt``/``apodt``) one epoch; ``epochs`` PPO epochs of minibatches, where A-PODT
mixes the attention parameters' gradients by eq. 5 after each backward pass; fold the batch into
the PODT graph; anneal the learning rate; log; checkpoint atomically. At the end: a
deterministic evaluation (``eval.json``) and a learning curve (``learning_curve.png``).
"""

from __future__ import annotations

import contextlib
import copy
import math
import random
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

# The Hydra config tree ships inside the package (package data), so that a wheel trains; the
# repository's top-level ``configs`` is a link to it.
CONFIG_DIR = Path(__file__).resolve().parents[1] / "configs"

__all__ = ["CONFIG_DIR", "main", "run"]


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


def _carrier(collector: Any) -> Any:
    carrier = getattr(collector, "_carrier", None)
    if carrier is None:
        raise RuntimeError(
            "this TorchRL Collector keeps no '_carrier' (the data of the step in flight); exact "
            "resume needs it: use the torchrl version pinned in setup.cfg"
        )
    return carrier


def _explained_variance(value: Any, target: Any) -> float:
    var = float(target.var())
    return float("nan") if var == 0 else 1.0 - float((target - value).var()) / var


# -- the run -----------------------------------------------------------------------------------
def run(cfg: Any) -> dict[str, Any]:
    """Train with the composed config ``cfg``; returns the final evaluation summary.

    Every config error is a ValueError raised before any work starts; the run dir is then
    opened for this process alone (:func:`smile_marl.algos.run_dir.open_run`: lock, no
    overwriting, a resume checked against the saved run) and released at the end."""
    from smile_marl.algos.config import check_known_keys, derive
    from smile_marl.algos.run_dir import open_run

    check_known_keys(cfg)
    s = derive(cfg)
    start = _learning_rule(cfg, s)  # its own settings validated too, before the run dir opens
    opened = open_run(cfg, s)
    try:
        return start(opened)
    finally:
        opened.lock.release()


def _learning_rule(cfg: Any, s: Any) -> Any:
    """``run(opened)`` for the config's learning rule, its settings validated."""
    if s.loss == "cem":
        from smile_marl.algos.cem import cem_settings, run_cem

        c = cem_settings(cfg)
        return lambda opened: run_cem(opened, s, c)
    if s.loss == "ddpg":
        from smile_marl.algos.ddpg import ddpg_settings, run_ddpg

        d = ddpg_settings(cfg)
        return lambda opened: run_ddpg(opened, s, d)
    return lambda opened: _run_on_policy(opened, s)


def _run_on_policy(opened: Any, s: Any) -> dict[str, Any]:
    """PPO, A2C or REINFORCE (TorchRL's losses) in the run dir ``opened``."""
    import torch
    from torchrl.collectors import Collector

    from smile_marl.algos import logging as metric_log
    from smile_marl.algos.build import base_env, build_modules, make_training_env
    from smile_marl.algos.checkpoint import save_checkpoint
    from smile_marl.algos.episodes import finish_run
    from smile_marl.coordination import doi_diagnostics

    run_dir, ckpt_path, resolved = opened.run_dir, opened.checkpoint_path, opened.resolved

    torch.set_num_threads(s.threads)
    torch.manual_seed(s.seed)
    np.random.seed(s.seed)  # noqa: NPY002 - for third-party code using the global RNG
    random.seed(s.seed)
    # Same results run after run (and after resume) on CPU: no nondeterministic kernels.
    torch.use_deterministic_algorithms(True, warn_only=True)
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
    optim = torch.optim.Adam(ppo_params, lr=s.lr, eps=1e-5, fused=True)
    pred_optim = (
        torch.optim.Adam(predictor_params, lr=s.predictor_lr, fused=True) if has_predictor else None
    )
    collect_policy = mods.policy if device.type == "cpu" else copy.deepcopy(mods.policy).cpu()
    collector = Collector(
        env,
        collect_policy,
        frames_per_batch=s.frames_per_batch,
        total_frames=-1,
        device="cpu",
        storing_device="cpu",
        auto_register_policy_transforms=False,
    )
    scaler = RewardScaler(s.num_envs, s.gamma)
    perm_gen = torch.Generator().manual_seed(s.seed + 1)

    start_it, frames, elapsed = 0, 0, 0.0
    ck = opened.checkpoint
    if ck is not None:
        mods.policy.load_state_dict(ck["policy"])
        mods.critic.load_state_dict(ck["critic"])
        loss.load_state_dict(ck["loss"])
        optim.load_state_dict(ck["optim"])
        if pred_optim is not None:
            pred_optim.load_state_dict(ck["pred_optim"])
        collector.load_state_dict(ck["collector"])
        if ck["transform"] is not None:  # after the collector's own reset touched the stats
            env.transform.load_state_dict(ck["transform"])
        base.engine.set_state(ck["engine"])
        _carrier(collector).update(ck["carrier"])
        scaler.load_state_dict(ck["scaler"])
        torch.set_rng_state(ck["torch_rng"])
        perm_gen.set_state(ck["perm_rng"])
        np.random.set_state(ck["numpy_rng"])  # noqa: NPY002 - restores the global RNG
        random.setstate(ck["python_rng"])
        start_it, frames, elapsed = ck["iteration"], ck["frames"], ck["elapsed"]
        if collect_policy is not mods.policy:
            collect_policy.load_state_dict(mods.policy.state_dict())
    evals = metric_log.EvalLog(run_dir, s.eval_every, resume_from=start_it if ck else None)

    def checkpoint(iteration: int) -> None:
        save_checkpoint(
            {
                "iteration": iteration,
                "frames": frames,
                "elapsed": elapsed,
                "policy": mods.policy.state_dict(),
                "critic": mods.critic.state_dict(),
                "loss": loss.state_dict(),
                "optim": optim.state_dict(),
                "pred_optim": None if pred_optim is None else pred_optim.state_dict(),
                "collector": collector.state_dict(),
                "transform": env.transform.state_dict() if env is not base else None,
                "engine": base.engine.get_state(),
                "carrier": _carrier(collector).clone(),
                "scaler": scaler.state_dict(),
                "torch_rng": torch.get_rng_state(),
                "perm_rng": perm_gen.get_state(),
                "numpy_rng": np.random.get_state(),  # noqa: NPY002
                "python_rng": random.getstate(),
                "env_id": s.env_id,
                "method": s.method,
                "config": resolved,
            },
            ckpt_path,
        )

    if ck is None:
        checkpoint(0)  # the run can resume from its first moment: its dir is never left bare
    logger = opened.open_logger(s, resume_from=start_it if ck is not None else None)
    batches = iter(collector)
    last_return: float | None = None
    for it in range(start_it, s.iterations):
        t0 = time.perf_counter()
        batch = next(batches)  # [N, T]
        t_collect = time.perf_counter() - t0
        frames += batch.numel()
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
            for group in optim.param_groups:
                group["lr"] = s.lr * (1.0 - it / s.iterations)
        stats: dict[str, list[float]] = {k: [] for k in ("obj", "crit", "ent", "kl", "clip", "al")}
        for _ in range(s.epochs):
            for idx in torch.randperm(n, generator=perm_gen).split(s.minibatch_size):
                mb = data[idx.to(device)]
                # eq. 5 in one backward where the two gradients need not be apart
                single = s.method == "apodt" and coord.tau < 1.0 and coord.config.scale == "raw"
                capture = coord.capture_attention() if single else contextlib.nullcontext()
                with coord.shared_forward(), capture as cap:  # actor and critic: one pass
                    out = loss(mb)
                total = sum(v for k, v in out.items() if k.startswith("loss_"))
                single = single and bool(cap)
                if single:
                    align = coord.single_pass_alignment(cap[0], mb)
                    total = total + coord.single_pass_coefficient * align
                optim.zero_grad()
                total.backward()
                if single:
                    coord.finish_single_pass()
                    stats["al"].append(float(align.detach()))
                elif s.method == "apodt":
                    stats["al"].append(float(coord.mix_gradients(mb)))
                torch.nn.utils.clip_grad_norm_(ppo_params, s.max_grad_norm)
                optim.step()
                for name, keys in _LOSS_STATS.items():  # PPO, A2C and REINFORCE name them apart
                    value = next((out[k] for k in keys if k in out.keys()), None)
                    stats[name].append(float("nan") if value is None else float(value.detach()))
        if has_predictor:
            coord.update_doi(data)  # after the update: PPO's ratio used the collecting graph
        if collect_policy is not mods.policy:
            collect_policy.load_state_dict(mods.policy.state_dict())
        t_update = time.perf_counter() - t1
        elapsed += time.perf_counter() - t0

        if len(ended):
            last_return = float(ended.float().mean())
        sps = batch.numel() / (time.perf_counter() - t0)
        eval_mean = None
        if evals.due(frames - batch.numel(), frames, last=it + 1 == s.iterations):
            result = evaluate(mods.policy, env, s, frames=frames)
            evals.record(it + 1, frames, result, final=it + 1 == s.iterations)
            eval_mean = result["mean"]
        logger.log(
            {
                "iteration": it + 1,
                "frames": frames,
                "time": round(elapsed, 3),
                "charts/episodic_return": float(ended.float().mean()) if len(ended) else None,
                "charts/episodic_length": float(lengths.float().mean()) if len(ended) else None,
                "charts/episodes": len(ended),
                "charts/SPS": sps,
                "charts/learning_rate": optim.param_groups[0]["lr"],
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
                "eval/return_mean": eval_mean,
                "time/collect": t_collect,
                "time/update": t_update,
            }
        )
        if s.progress:
            metric_log.print_progress(it + 1, s.iterations, frames, sps, last_return)
        if (it + 1) % s.checkpoint_every == 0 or it + 1 == s.iterations:
            checkpoint(it + 1)
    if s.progress:
        sys.stderr.write("\n")
    collector.shutdown()

    result = evals.final(frames, lambda: evaluate(mods.policy, env, s, frames=frames))
    return finish_run(run_dir, result, logger, evals, iteration=s.iterations)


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


def main() -> None:
    """The ``smile-train`` console script (Hydra: ``smile-train key=value …``, ``--help``)."""
    if not CONFIG_DIR.is_dir():
        raise SystemExit(
            f"smile-train: no configs/ folder at {CONFIG_DIR}: this smile_marl was installed "
            "without its package data; reinstall it (pip install smile-marl[torchrl])"
        )
    import hydra

    from smile_marl.errors import exit_on_user_error

    args = sys.argv[1:]
    if not any(a.startswith("-") for a in args):  # a plain run (not --help, --cfg, -m, …)
        with exit_on_user_error("smile-train"):
            _compose_or_say_why([a for a in args if not a.lstrip("+~").startswith("hydra.")])
    hydra.main(config_path=str(CONFIG_DIR), config_name="config", version_base=None)(_hydra_run)()


def _compose_or_say_why(overrides: list[str]) -> None:
    """Compose the config as Hydra will, so that its errors (an unknown group option, a key
    without ``+``, an override it cannot parse) are one line like ours, not Hydra's report."""
    from hydra import compose, initialize_config_dir
    from hydra.errors import HydraException

    try:
        with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
            compose("config", overrides=overrides)
    except HydraException as err:
        lines = [ln.strip() for ln in str(err).splitlines() if ln.strip()]
        if "Config search path:" in lines:  # an unknown option: keep the options, not the path
            lines = lines[: lines.index("Config search path:")]
        parts: list[str] = []
        for ln in (ln for ln in lines if not ln.startswith("See https://")):
            if parts and parts[-1].endswith(":"):  # a list under a heading: one item per line
                parts[-1] += f" {ln}"
            elif parts and ": " in parts[-1] and parts[-1].split(": ")[0].startswith("Available"):
                parts[-1] += f", {ln}"
            else:
                parts.append(ln.rstrip("."))
        text = "; ".join(parts).replace("In 'config': ", "")
        raise ValueError(f"config: {text}") from None


def _hydra_run(cfg: Any) -> None:
    from smile_marl.errors import exit_on_user_error

    with exit_on_user_error("smile-train"):
        run(cfg)


if __name__ == "__main__":
    main()
