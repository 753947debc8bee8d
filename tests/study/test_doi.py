"""H4's statistics on synthetic sequences: MI is 0 for independent labels and H(x) for a copy;
the circular-shift null removes the share of MI that autocorrelation alone produces."""

from __future__ import annotations

import numpy as np
import pytest

from smile_marl.study.doi import excess_mutual_information, mutual_information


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
