"""Reading a DoI matrix as a graph: links, their direction, and the most-attended joint.

Row ``i`` of the DoI matrix ``W`` ``[n, n]`` is how much agent ``i`` needs every agent ``j``.
With a threshold ``θ_i`` per row (default: ``1 / |S_i|``, an even share of the agents row ``i``
weighs at all, ``S_i = {j : W[i, j] > 0}``; that is ``1/n`` for dense attention and
``1/(k + 1)`` for attention over ``k`` PODT links), or one ``θ`` for all rows:

* ``i → j`` is a **link** when ``i ≠ j`` and ``W[i, j] ≥ θ_i`` ("``i`` attends to ``j``" more
  than an even share);
* a link is **bidirectional** when ``j → i`` is a link too, else **one-way**;
* the **most-attended** joint is ``argmax_j Σ_{i≠j} W[i, j]``, defined only when some
  off-diagonal weight is positive; joints within 0.1 % of that maximum are reported as tied
  (``focus`` is the lowest index, ``tied`` all of them), and all of them are circled.

For ``doi=none`` (and single-agent runs) ``W`` is the identity: no links, no most-attended joint.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Graph", "GraphStyle", "read_graph", "row_thresholds"]


@dataclass(frozen=True)
class GraphStyle:
    """How the graph is read and drawn.

    Attributes:
        threshold: the link threshold ``θ`` for every row; ``None``: ``1/|S_i|`` per row.
        bidirectional: colour of a link in both directions (RGB hex).
        one_way: colour of a one-way link's arrow.
        focus: colour of the circle around the most-attended joint.
        joint: colour of the joint markers.
    """

    threshold: float | None = None
    bidirectional: str = "#1f77b4"
    one_way: str = "#ff7f0e"
    focus: str = "#d62728"
    joint: str = "#ffffff"

    def __post_init__(self) -> None:
        if self.threshold is not None and not (
            isinstance(self.threshold, (int, float)) and 0.0 < self.threshold <= 1.0
        ):
            raise ValueError(f"threshold: expected a number in (0, 1], got {self.threshold!r}")
        for name in ("bidirectional", "one_way", "focus", "joint"):
            value = getattr(self, name)
            if not _is_hex(value):
                raise ValueError(f"{name} colour: expected '#rrggbb', got {value!r}")

    def theta(self) -> float | None:
        """The fixed threshold, or None for the per-row default."""
        return float(self.threshold) if self.threshold is not None else None

    def describe(self) -> str:
        if self.threshold is not None:
            return f"DoI >= {self.threshold:.3g}"
        return "DoI >= an even share of the row's support"


def _is_hex(value: object) -> bool:
    if not isinstance(value, str) or len(value) != 7 or value[0] != "#":
        return False
    try:
        int(value[1:], 16)
    except ValueError:
        return False
    return True


def hex_rgb(value: str) -> tuple[int, int, int]:
    return int(value[1:3], 16), int(value[3:5], 16), int(value[5:7], 16)


@dataclass(frozen=True)
class Graph:
    """The links of one DoI matrix (agent indices)."""

    bidirectional: list[tuple[int, int]] = field(default_factory=list)  # i < j, both ways
    one_way: list[tuple[int, int]] = field(default_factory=list)  # (i, j): i attends to j only
    focus: int | None = None  # the most-attended joint
    tied: list[int] = field(default_factory=list)  # every joint tied for most attended
    attention_received: list[float] = field(default_factory=list)  # Σ_{i≠j} W[i, j] per j

    @property
    def empty(self) -> bool:
        return not self.bidirectional and not self.one_way


def row_thresholds(doi: np.ndarray) -> np.ndarray:
    """The default ``θ_i = 1 / |{j : W[i, j] > 0}|`` per row of ``doi`` ``[n, n]``."""
    support = (np.asarray(doi) > 1e-6).sum(axis=-1)
    return 1.0 / np.maximum(support, 1)


def read_graph(doi: np.ndarray, threshold: float | None = None) -> Graph:
    """The :class:`Graph` of ``doi`` ``[n, n]`` at ``threshold`` (None: per row, see above)."""
    w = np.asarray(doi, dtype=np.float64)
    if w.ndim != 2 or w.shape[0] != w.shape[1]:
        raise ValueError(f"doi: expected a square [n, n] matrix, got shape {w.shape}")
    n = w.shape[0]
    off = w * (1.0 - np.eye(n))
    theta = row_thresholds(w)[:, None] if threshold is None else float(threshold)
    link = (off >= theta - 1e-9) & (off > 0)
    both = [(i, j) for i in range(n) for j in range(i + 1, n) if link[i, j] and link[j, i]]
    one = [(i, j) for i in range(n) for j in range(n) if link[i, j] and not link[j, i]]
    received = off.sum(axis=0)
    top = received.max()
    tied = [int(j) for j in np.flatnonzero(received >= top * (1 - 1e-3))] if top > 0 else []
    focus = tied[0] if tied else None
    return Graph(both, one, focus, tied, received.tolist())
