"""Interpretation: a trained run's coordination graph drawn on the moving robot (torch extra).

``smile-explain RUN_DIR`` (or :func:`explain`) rolls out the deterministic policy, records the DoI
matrix, joint positions and floor contacts per step (:mod:`~smile_marl.explain.trace`), labels
postures (:mod:`~smile_marl.explain.postures`), reads each DoI matrix as a graph
(:mod:`~smile_marl.explain.graph`), draws it on rendered or schematic frames
(:mod:`~smile_marl.explain.views`, :mod:`~smile_marl.explain.draw`) and writes the panel, GIF,
heatmaps, DoI-over-time plot and JSON summary (:mod:`~smile_marl.explain.report`).
"""

from __future__ import annotations

from smile_marl.explain.cli import explain, main
from smile_marl.explain.graph import Graph, GraphStyle, read_graph
from smile_marl.explain.postures import segment

__all__ = ["Graph", "GraphStyle", "explain", "main", "read_graph", "segment"]
