"""The coordination graph drawn over a frame (Pillow): links, arrows, the most-attended joint.

Agent ``i``'s joint sits at pixel ``points[i]``. A bidirectional link is a line in
``style.bidirectional``; a one-way link ``i → j`` ("``i`` attends to ``j``") an arrow from ``i``
to ``j`` in ``style.one_way``; the most-attended joint (or the joints tied for it) is circled in
``style.focus``; every joint is a small disc with its agent index. A legend and an optional
caption go in the top-left corner.
"""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from smile_marl.explain.graph import Graph, GraphStyle, hex_rgb

__all__ = ["overlay"]

_JOINT_R = 5
_FOCUS_R = 11


def _font(size: int) -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1
        return ImageFont.load_default()


def _arrow(
    draw: ImageDraw.ImageDraw, p: np.ndarray, q: np.ndarray, colour: tuple, width: int
) -> None:
    d = q - p
    length = float(np.hypot(*d))
    if length < 1e-6:
        return
    u = d / length
    end = q - u * (_JOINT_R + 2)  # stop at the target's marker
    start = p + u * (_JOINT_R + 1)
    if float(np.dot(end - start, u)) <= 0:
        return
    head = min(10.0, 0.45 * length)
    base = end - u * head
    normal = np.array([-u[1], u[0]])
    draw.line([tuple(start), tuple(base)], fill=colour, width=width)
    tri = [tuple(end), tuple(base + normal * head * 0.5), tuple(base - normal * head * 0.5)]
    draw.polygon(tri, fill=colour)


def overlay(
    image: np.ndarray,
    points: np.ndarray,
    graph: Graph,
    style: GraphStyle,
    *,
    caption: str | None = None,
    legend: bool = True,
) -> np.ndarray:
    """``image`` ``[H, W, 3]`` uint8 with ``graph`` drawn at joint pixels ``points`` ``[n, 2]``."""
    im = Image.fromarray(np.ascontiguousarray(image)).convert("RGB")
    draw = ImageDraw.Draw(im)
    pts = np.asarray(points, dtype=np.float64)
    both, one, focus = hex_rgb(style.bidirectional), hex_rgb(style.one_way), hex_rgb(style.focus)
    for i, j in graph.bidirectional:
        draw.line([tuple(pts[i]), tuple(pts[j])], fill=both, width=3)
    for i, j in graph.one_way:
        _arrow(draw, pts[i], pts[j], one, 2)
    font = _font(10)
    joint = hex_rgb(style.joint)
    for k, (x, y) in enumerate(pts):
        r = _JOINT_R
        draw.ellipse([x - r, y - r, x + r, y + r], fill=joint, outline=(20, 20, 20), width=1)
        draw.text((x + r + 1, y - 2 * r), str(k), fill=(20, 20, 20), font=font)
    for k in graph.tied:
        x, y = pts[k]
        r = _FOCUS_R
        draw.ellipse([x - r, y - r, x + r, y + r], outline=focus, width=3)
    if legend or caption:
        _legend(draw, style, caption if caption else None, legend=legend, empty=graph.empty)
    return np.asarray(im)


def _legend(
    draw: ImageDraw.ImageDraw, style: GraphStyle, caption: str | None, *, legend: bool, empty: bool
) -> None:
    font = _font(11)
    rows: list[tuple[str, str]] = []
    if legend:
        rows += [("line", "both ways"), ("arrow", "one way: i -> j, i attends to j")]
        rows += [("circle", "most attended joint")]
        if empty:
            rows.append(("", "(no links at this threshold)"))
    lines = ([caption] if caption else []) + [r[1] for r in rows]
    width = max(int(draw.textlength(t, font=font)) for t in lines) + 34
    height = 15 * len(lines) + 6
    draw.rectangle([4, 4, 4 + width, 4 + height], fill=(255, 255, 255), outline=(120, 120, 120))
    y = 7
    if caption:
        draw.text((9, y), caption, fill=(0, 0, 0), font=font)
        y += 15
    for kind, text in rows:
        cy = y + 7
        if kind == "line":
            draw.line([(9, cy), (29, cy)], fill=hex_rgb(style.bidirectional), width=3)
        elif kind == "arrow":
            _arrow(draw, np.array([2.0, cy]), np.array([36.0, cy]), hex_rgb(style.one_way), 2)
        elif kind == "circle":
            draw.ellipse([13, cy - 6, 25, cy + 6], outline=hex_rgb(style.focus), width=2)
        draw.text((34, y), text, fill=(0, 0, 0), font=font)
        y += 15
