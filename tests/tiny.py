"""Tiny training configs for smoke tests (a few thousand frames): the one place their settings
live. The test folders that train import the ``tiny_cfg`` fixture from here in their conftest."""

from __future__ import annotations

import pytest

pytest.importorskip("torchrl")
pytest.importorskip("hydra")

from hydra import compose, initialize_config_dir

from smile_marl.algos.train import CONFIG_DIR

TINY = [
    "algo.num_envs=4",
    "algo.frames_per_batch=512",
    "algo.minibatch_size=256",
    "algo.epochs=2",
    "algo.eval.episodes=2",
    "algo.checkpoint_every=1",
    "env.max_cycles=100",
    "total_frames=1536",
    "logger=none",
]


@pytest.fixture
def tiny_cfg(tmp_path):
    """``tiny_cfg(*overrides)`` → a composed config running in a fresh run dir (the ``algo.*``
    keys of :data:`TINY` only where the chosen learning rule's group has them)."""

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
