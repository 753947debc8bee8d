"""Reading a DoI matrix as a graph: links, their direction, and the most-attended joint.

Row ``i`` of the DoI matrix ``W`` ``[n, n]`` is how much agent ``i`` needs every agent ``j``.
With a threshold ``θ`` (default ``1/n``: more than an even share of a row that sums to 1):

* ``i → j`` is a **link** when ``i ≠ j`` and ``W[i, j] ≥ θ`` ("``i`` attends to ``j``");
* a link is **bidirectional** when ``j → i`` is a link too, else **one-way**;
* the **most-attended** joint is ``argmax_j Σ_{i≠j} W[i, j]``, defined only when some
  off-diagonal weight is positive; joints within 0.1 % of that maximum are reported as tied
  (``focus`` is the lowest index, ``tied`` all of them), and all of them are circled.

For ``doi=none`` (and single-agent runs) ``W`` is the identity: no links, no most-attended joint.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Graph", "GraphStyle", "read_graph"]


@dataclass(frozen=True)
class GraphStyle:
    """How the graph is read and drawn.

    Attributes:
        threshold: the link threshold ``θ``; ``None``: ``1/n``.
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

    def theta(self, n: int) -> float:
        return float(self.threshold) if self.threshold is not None else 1.0 / n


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


def read_graph(doi: np.ndarray, threshold: float) -> Graph:
    """The :class:`Graph` of ``doi`` ``[n, n]`` at ``threshold``."""
    w = np.asarray(doi, dtype=np.float64)
    if w.ndim != 2 or w.shape[0] != w.shape[1]:
        raise ValueError(f"doi: expected a square [n, n] matrix, got shape {w.shape}")
    n = w.shape[0]
    off = w * (1.0 - np.eye(n))
    link = (off >= threshold - 1e-9) & (off > 0)
    both = [(i, j) for i in range(n) for j in range(i + 1, n) if link[i, j] and link[j, i]]
    one = [(i, j) for i in range(n) for j in range(n) if link[i, j] and not link[j, i]]
    received = off.sum(axis=0)
    top = received.max()
    tied = [int(j) for j in np.flatnonzero(received >= top * (1 - 1e-3))] if top > 0 else []
    focus = tied[0] if tied else None
    return Graph(both, one, focus, tied, received.tolist())
