"""Tiny trained runs (one training batch) to explain, made once per test session."""

from __future__ import annotations

import pytest

pytest.importorskip("torchrl")
pytest.importorskip("hydra")

from hydra import compose, initialize_config_dir

from smile_marl.algos.train import CONFIG_DIR, run
from tests.tiny import tiny_settings

TINY = tiny_settings(
    num_envs=2,
    frames_per_batch=256,
    minibatch_size=128,
    epochs=1,
    eval_episodes=1,
    max_cycles=60,
    total_frames=256,
)  # one batch


@pytest.fixture(scope="session")
def trained(finished_run):
    """``trained(env, doi, *overrides)`` → the run dir of a one-batch run (the session's
    :func:`~tests.conftest.finished_run`, with this folder's settings over the tiny ones)."""

    def make(env: str = "halfcheetah", doi: str = "apodt", *overrides: str):
        return finished_run(*TINY, f"env={env}", f"doi={doi}", *overrides)

    return make


@pytest.fixture(scope="session")
def tiny_cfg_cem(tmp_path_factory):
    """The run dir of a tiny CEM run (a baseline without a TorchRL policy)."""
    run_dir = tmp_path_factory.mktemp("cem") / "run"
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
        cfg = compose(
            "config",
            overrides=[
                *TINY[4:],  # CEM's group has no collector: not the on-policy keys
                "env=hopper",
                "env.view=robot",
                "doi=none",
                "algo=cem",
                "algo.cem.population=4",
                "total_frames=256",
                f"run_dir={run_dir}",
            ],
        )
    run(cfg)
    return run_dir
