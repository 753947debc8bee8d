"""The deterministic evaluation of a TorchRL policy on the batched env: one episode per sub-env.

:func:`evaluation_env` builds the env a run is evaluated on (``episodes`` sub-envs seeded
``seed + k``, inside the run's frozen observation statistics when it normalises observations);
:func:`deterministic_returns` plays it with the policy's mean action until every sub-env has
finished its first episode and returns those episodes' returns. The trainer's evaluation
(``eval.json``, ``evals.jsonl``) is exactly these two calls; ``on_step`` lets a caller look at
every step the evaluation takes without changing it (the study's graph diagnostics record the
DoI matrix and the contacts on this very path, so their returns are the evaluation's).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["EVAL_SEED_OFFSET", "deterministic_returns", "evaluation_env"]

EVAL_SEED_OFFSET = 10_000
"""A run with seed ``s`` is evaluated on env seeds ``s + 10000 + k``, never used in training."""


def evaluation_env(s: Any, *, episodes: int, seed: int, transform: Any = None) -> Any:
    """The batched TorchRL env of the run settings ``s`` with ``episodes`` sub-envs seeded
    ``seed + k``, inside ``transform`` (a frozen observation normaliser) when it is given."""
    from torchrl.envs import TransformedEnv

    from smile_marl.algos.build import make_batched_env

    base = make_batched_env(s, num_envs=episodes, seed=seed)
    return base if transform is None else TransformedEnv(base, transform)


def deterministic_returns(
    policy: Any,
    env: Any,
    *,
    max_cycles: int,
    on_step: Callable[[Any, list[int]], None] | None = None,
) -> list[float]:
    """The returns of the first episode of every sub-env of ``env`` under ``policy``'s
    deterministic (mean) action, in sub-env order.

    ``on_step(td, pending)`` is called after the policy has acted and before the env steps:
    ``td`` holds the observations and the action (and whatever the policy wrote, such as
    ``(group, "doi")``), the env still holds the state acted on, and ``pending`` lists the
    sub-envs whose first episode is still running.
    """
    import torch
    from torchrl.envs import ExplorationType, set_exploration_type

    n = int(env.batch_size[0])
    returns: list[float | None] = [None] * n
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        td = env.reset()
        for _ in range(max_cycles):
            td = policy(td)
            if on_step is not None:
                on_step(td, [k for k in range(n) if returns[k] is None])
            td, nxt = env.step_and_maybe_reset(td)
            done = td["next", "done"][:, 0]
            ret = td["next", "episode_return"][:, 0]
            for k in torch.nonzero(done).flatten().tolist():
                if returns[k] is None:
                    returns[k] = float(ret[k])
            if all(r is not None for r in returns):
                break
            td = nxt
    return returns  # type: ignore[return-value]
