"""Reading DoI matrices as graphs: link direction, threshold, most-attended joint, styles."""

from __future__ import annotations

import numpy as np
import pytest

from smile_marl.explain.graph import GraphStyle, read_graph, row_thresholds


def test_bidirectional_and_one_way_links() -> None:
    w = np.array(
        [
            [0.4, 0.5, 0.1],  # 0 attends to 1
            [0.5, 0.5, 0.0],  # 1 attends to 0: 0-1 both ways
            [0.6, 0.0, 0.4],  # 2 attends to 0 only: one way 2 -> 0
        ]
    )
    g = read_graph(w, threshold=0.3)
    assert g.bidirectional == [(0, 1)]
    assert g.one_way == [(2, 0)]
    assert g.focus == 0 and g.tied == [0]  # column sums off the diagonal: 1.1, 0.5, 0.1
    assert g.attention_received == pytest.approx([1.1, 0.5, 0.1])


def test_threshold_is_inclusive_and_default_is_an_even_share() -> None:
    w = np.full((4, 4), 0.25)  # "full": every agent weighs every agent evenly
    assert GraphStyle().theta() is None  # the per-row default
    np.testing.assert_allclose(row_thresholds(w), 0.25)
    g = read_graph(w)
    assert len(g.bidirectional) == 6 and not g.one_way
    assert g.tied == [0, 1, 2, 3]  # a tie is reported, not broken silently
    assert read_graph(w, 0.26).empty


def test_default_threshold_is_an_even_share_of_each_rows_support() -> None:
    # sparse attention: each row weighs itself and two others (k = 2); 1/3 is an even share
    w = np.array(
        [
            [0.30, 0.40, 0.30, 0.00],
            [0.20, 0.30, 0.00, 0.50],
            [0.00, 0.00, 1.00, 0.00],  # only itself: no link
            [0.25, 0.25, 0.25, 0.25],  # dense row: 1/4
        ]
    )
    np.testing.assert_allclose(row_thresholds(w), [1 / 3, 1 / 3, 1.0, 0.25])
    g = read_graph(w)
    assert g.one_way == [(0, 1), (3, 0), (3, 2)] and g.bidirectional == [(1, 3)]
    assert g.one_way != read_graph(w, 0.2).one_way  # a fixed threshold reads other links


def test_identity_is_an_empty_graph_without_focus() -> None:
    g = read_graph(np.eye(5), threshold=0.2)
    assert g.empty and g.focus is None and g.tied == []


def test_diagonal_never_links() -> None:
    w = np.diag([1.0, 1.0]) + np.array([[0, 0.2], [0.0, 0]])
    g = read_graph(w, threshold=0.1)
    assert g.one_way == [(0, 1)] and g.bidirectional == []


@pytest.mark.parametrize("bad", [np.zeros((2, 3)), np.zeros(4), np.zeros((2, 2, 2))])
def test_non_square_doi_is_an_error(bad: np.ndarray) -> None:
    with pytest.raises(ValueError, match=r"doi: expected a square \[n, n\] matrix"):
        read_graph(bad, 0.5)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"threshold": 0.0}, "threshold: expected a number in"),
        ({"threshold": 1.5}, "threshold: expected a number in"),
        ({"one_way": "orange"}, "one_way colour: expected '#rrggbb'"),
        ({"focus": "#12345g"}, "focus colour"),
    ],
)
def test_bad_style_is_an_error(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        GraphStyle(**kwargs)
