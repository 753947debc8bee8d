"""Tiny training runs for tests (a few hundred to a few thousand frames): the one place their
settings live (:func:`tiny_settings`). The test folders that train in-process import the
``tiny_cfg`` fixture from here in their conftest; those that start ``smile-train`` take the
overrides."""

from __future__ import annotations

import pytest


def tiny_settings(
    *,
    num_envs: int = 4,
    frames_per_batch: int = 512,
    minibatch_size: int = 256,
    epochs: int = 2,
    eval_episodes: int = 2,
    max_cycles: int = 100,
    total_frames: int | None = 1536,
    on_policy: bool = True,
    checkpoint_every: int | None = 1,
    logger: bool = True,
) -> list[str]:
    """``smile-train`` overrides of a tiny run: one thread (runs side by side never thrash), no
    logger but metrics.csv (``logger=False``: the caller chooses it, as smile-grid does);
    ``on_policy=False`` leaves out the on-policy group's keys (CEM, DDPG and a plugin's rule have
    their own); ``None`` leaves a key at its default."""
    out = [
        f"algo.num_envs={num_envs}",
        f"algo.frames_per_batch={frames_per_batch}",
        f"algo.minibatch_size={minibatch_size}",
        f"algo.epochs={epochs}",
    ] if on_policy else []  # fmt: skip
    out += [f"algo.eval.episodes={eval_episodes}", f"env.max_cycles={max_cycles}"]
    out += [f"algo.checkpoint_every={checkpoint_every}"] if checkpoint_every is not None else []
    out += [f"total_frames={total_frames}"] if total_frames is not None else []
    return [*out, *(["logger=none"] if logger else []), "threads=1"]


#: the default tiny run: 3 iterations of 512 frames, 4 robots, 2 epochs
TINY = tiny_settings()
#: a grid's tiny runs (the grid sets total_frames): batches of 128 frames, 2 robots, 1 epoch
GRID_TINY = tiny_settings(num_envs=2, frames_per_batch=128, minibatch_size=64, epochs=1,
                          eval_episodes=1, max_cycles=50, total_frames=None,
                          logger=False)  # fmt: skip


@pytest.fixture
def tiny_cfg(tmp_path):
    """``tiny_cfg(*overrides)`` → a composed config running in a fresh run dir (the ``algo.*``
    keys of :data:`TINY` only where the chosen learning rule's group has them)."""

    from hydra import compose, initialize_config_dir

    from smile_marl.algos.train import CONFIG_DIR

    def make(*overrides: str, run_dir=None):
        with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
            groups = [o for o in overrides if o.split("=")[0] in ("algo", "doi", "env")]
            algo = compose("config", overrides=groups).algo
            tiny = [o for o in TINY if not o.startswith("algo.") or _has(algo, o)]
            return compose(
                "config", overrides=[*tiny, f"run_dir={run_dir or tmp_path / 'run'}", *overrides]
            )

    return make


def _has(algo, override: str) -> bool:
    node = algo
    for part in override.split("=")[0].split(".")[1:]:
        if part not in node:
            return False
        node = node[part]
    return True
