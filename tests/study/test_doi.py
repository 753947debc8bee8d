"""H4's statistics on synthetic sequences: MI is 0 for independent labels and H(x) for a copy;
the circular-shift null removes the share of MI that autocorrelation alone produces."""

from __future__ import annotations

import numpy as np
import pytest

from smile_marl.study.doi import excess_mutual_information, mutual_information
from tests.tiny import tiny_settings


def test_mutual_information_known_values() -> None:
    x = np.array(["a", "b"] * 50)
    assert mutual_information(x, x) == pytest.approx(1.0)  # one bit
    assert mutual_information(x, np.zeros(100)) == pytest.approx(0.0)
    y = np.array([0, 0, 1, 1] * 25)  # independent of x's alternation
    assert mutual_information(x, y) == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(ValueError, match="equal length"):
        mutual_information(x, y[:10])


def test_a_posture_dependent_graph_has_excess_mi_and_an_independent_one_none() -> None:
    rng = np.random.default_rng(0)
    T, episodes = 400, 5
    episode = np.repeat(np.arange(episodes), T)
    # postures in long runs (autocorrelated), as a gait gives them
    labels = np.concatenate([np.repeat(rng.integers(0, 3, T // 20), 20) for _ in range(episodes)])
    follows = np.stack([labels, (labels + 1) % 3], axis=1)  # argmax that follows the posture
    noisy = np.where(rng.random(follows.shape) < 0.3, rng.integers(0, 3, follows.shape), follows)
    dep = excess_mutual_information(labels, noisy, episode, shifts=100, seed=1)
    assert dep["excess_mi"] > 0.3 and dep["p_value"] < 0.02
    # an argmax sequence with its own slow runs but unrelated to the posture
    other = np.concatenate([np.repeat(rng.integers(0, 3, T // 25), 25) for _ in range(episodes)])
    ind = excess_mutual_information(labels, other, episode, shifts=100, seed=1)
    assert abs(ind["excess_mi"]) < 0.05 and ind["p_value"] > 0.05


@pytest.mark.integration
@pytest.mark.parametrize("env", ["halfcheetah", "hopper"])
def test_graph_diagnostics_replay_the_trainers_own_evaluation(env: str, tmp_path) -> None:
    """H4's rollout is the final evaluation itself: the same returns to the last bit, one
    recorded step per step of each first episode (Hopper's end early), and a mismatch is
    reported as not analysable, not silently analysed."""
    pytest.importorskip("torchrl")
    import json

    from hydra import compose, initialize_config_dir

    from smile_marl.algos import train
    from smile_marl.study.doi import graph_diagnostics, record_evaluation

    run_dir = tmp_path / "run"
    overrides = [
        f"env={env}",
        "doi=attention",
        *tiny_settings(epochs=1, eval_episodes=3, total_frames=1024, checkpoint_every=None),
        "seed=7",
        f"run_dir={run_dir}",
    ]
    with initialize_config_dir(config_dir=str(train.CONFIG_DIR), version_base=None):
        train.run(compose("config", overrides=overrides))
    final = json.loads((run_dir / "eval.json").read_text())["returns"]

    steps = record_evaluation(run_dir, episodes=3, seed=7 + 10_000)
    assert steps.returns == final  # bit for bit: the same computation
    lengths = np.bincount(steps.episode, minlength=3)
    n = 6 if env == "halfcheetah" else 3
    assert steps.doi.shape == (len(steps.episode), n, n)
    np.testing.assert_allclose(steps.doi.sum(-1), 1.0, rtol=1e-5)  # attention rows are softmaxes
    if env == "halfcheetah":
        assert lengths.tolist() == [100, 100, 100]  # never terminates: truncated at max_cycles
    else:
        assert lengths.min() >= 1 and lengths.max() <= 100
    assert steps.ground.any()  # the robots stand on the floor at some step

    diag = graph_diagnostics(run_dir, final_returns=final, seed=7)
    assert diag["analysable"] and diag["returns_max_rel_diff"] == 0.0
    assert diag["steps"] == len(steps.episode) == sum(diag["postures"].values())
    assert 0.0 < diag["relative_row_entropy"] <= 1.0
    assert 0.0 <= diag["p_value"] <= 1.0

    shifted = [r + 0.01 * max(1.0, abs(r)) for r in final]
    bad = graph_diagnostics(run_dir, final_returns=shifted, seed=7)
    assert bad.keys() == {"analysable", "returns_max_rel_diff"} and not bad["analysable"]
    assert 0.009 < bad["returns_max_rel_diff"] < 0.011
