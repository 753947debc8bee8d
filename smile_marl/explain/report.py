"""Everything ``smile-explain`` writes, from a recorded :class:`~smile_marl.explain.trace.Trace`.

=======================  ==============================================================
file                     what
=======================  ==============================================================
``postures.png``         one representative frame per posture, graph overlaid (Figure 1)
``frames/<posture>.png`` those frames one by one
``episode.gif``          episode 0 with the overlay (``episode.mp4`` too with an encoder)
``doi_heatmaps.png``     the mean DoI matrix per posture
``doi_over_time.png``    the strongest links' DoI along episode 0 (the GIF's steps), shaded
                         by posture
``summary.json``         mean DoI, most-attended joint and link counts per posture
=======================  ==============================================================
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from PIL import Image

from smile_marl.explain.draw import overlay
from smile_marl.explain.graph import Graph, GraphStyle, read_graph
from smile_marl.explain.postures import DESCRIPTIONS, ORDER, segments
from smile_marl.explain.trace import Trace

__all__ = ["representative_steps", "summarize", "write_report"]

_POSTURE_COLOURS = {
    "stance": "#2ca02c",
    "flight": "#9467bd",
    "landing": "#8c564b",
    "fallen": "#7f7f7f",
    "swimming": "#17becf",
}


def representative_steps(labels: np.ndarray, episode: np.ndarray) -> dict[str, int]:
    """Per posture, the middle step of its longest segment (ties: the earliest)."""
    best: dict[str, tuple[int, int]] = {}
    for label, start, stop in segments(labels, episode):
        if label not in best or stop - start > best[label][1]:
            best[label] = ((start + stop - 1) // 2, stop - start)
    return {k: best[k][0] for k in ORDER if k in best}


def _graph_json(g: Graph, agents: list[str]) -> dict[str, Any]:
    return {
        "bidirectional": len(g.bidirectional),
        "one_way": len(g.one_way),
        "bidirectional_pairs": [[agents[i], agents[j]] for i, j in g.bidirectional],
        "one_way_pairs": [[agents[i], agents[j]] for i, j in g.one_way],
    }


def _stats(
    trace: Trace, mask: np.ndarray, theta: float | None, link_counts: np.ndarray
) -> dict[str, Any]:
    """Statistics of the steps in ``mask``; ``link_counts`` ``[T, 2]``: each step's
    (bidirectional, one-way) link counts."""
    doi = trace.doi[mask]
    mean = doi.mean(axis=0)
    g = read_graph(mean, theta)
    per_step = link_counts[mask].mean(axis=0)
    focus = None
    if g.focus is not None:
        focus = {
            "agent": trace.agents[g.focus],
            "joint": trace.joint_names[g.focus],
            "attention_received": round(float(g.attention_received[g.focus]), 6),
            "tied_with": [trace.agents[j] for j in g.tied if j != g.focus],
        }
    return {
        "steps": int(mask.sum()),
        "fraction": round(float(mask.mean()), 6),
        "mean_doi": np.round(mean, 6).tolist(),
        "doi_std_over_steps": round(float(doi.std(axis=0).mean()), 8),
        "most_attended": focus,
        "links": _graph_json(g, trace.agents),
        "links_per_step": {
            "bidirectional": round(float(per_step[0]), 4),
            "one_way": round(float(per_step[1]), 4),
        },
    }


def summarize(
    trace: Trace, labels: np.ndarray, style: GraphStyle, *, info: dict[str, Any]
) -> dict[str, Any]:
    """The JSON summary (see the module docstring); ``info`` adds run-level fields first."""
    theta = style.theta()
    reps = representative_steps(labels, trace.episode)
    graphs = (read_graph(w, theta) for w in trace.doi)  # once per step, for every posture
    counts = np.array([(len(g.bidirectional), len(g.one_way)) for g in graphs], dtype=float)
    postures = {}
    for label in ORDER:
        mask = labels == label
        if not mask.any():
            continue
        entry = {"description": DESCRIPTIONS[label], **_stats(trace, mask, theta, counts)}
        t = reps[label]
        entry["representative"] = {"episode": int(trace.episode[t]), "step": int(trace.step[t])}
        postures[label] = entry
    lengths = np.bincount(trace.episode).tolist()
    return {
        **info,
        "env": trace.env_id,
        "threshold": theta if theta is not None else "auto: 1/|support| per row",
        "style": asdict(style),
        "agents": [{"agent": a, "joint": j} for a, j in zip(trace.agents, trace.joint_names)],
        "episodes": [
            {"seed": s, "return": round(r, 4), "length": n}
            for s, r, n in zip(trace.seeds, trace.returns, lengths)
        ],
        "postures": postures,
        "overall": _stats(trace, np.ones(len(trace), dtype=bool), theta, counts),
    }


class _Renderer:
    """Renders recorded steps of a trace with the graph overlaid."""

    def __init__(self, view: Any, model: mujoco.MjModel, trace: Trace, style: GraphStyle) -> None:
        self.view, self.model, self.trace, self.style = view, model, trace, style
        self.data = mujoco.MjData(model)
        self.theta = style.theta()

    def __call__(self, t: int, caption: str | None, *, legend: bool = True) -> np.ndarray:
        tr = self.trace
        mujoco.mj_setState(self.model, self.data, tr.physics[t], mujoco.mjtState.mjSTATE_PHYSICS)
        mujoco.mj_forward(self.model, self.data)
        image, project = self.view.frame(self.data)
        graph = read_graph(tr.doi[t], self.theta)
        return overlay(
            image, project(tr.joint_pos[t]), graph, self.style, caption=caption, legend=legend
        )


def _panel(images: dict[str, np.ndarray], title: str, path: Path) -> None:
    from matplotlib.figure import Figure

    k = len(images)
    h, w = next(iter(images.values())).shape[:2]
    fig = Figure(figsize=(3.2 * k, 3.2 * h / w + 0.7), dpi=150)
    for i, (label, img) in enumerate(images.items()):
        ax = fig.add_subplot(1, k, i + 1)
        ax.imshow(img)
        ax.set_title(DESCRIPTIONS[label].split(":")[0], fontsize=10)
        ax.set_axis_off()
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path)


def _heatmaps(trace: Trace, labels: np.ndarray, summary: dict, path: Path) -> None:
    from matplotlib.figure import Figure

    names = [f"{i}:{j}" for i, j in enumerate(trace.joint_names)]
    items = [(k, np.array(v["mean_doi"])) for k, v in summary["postures"].items()]
    items.append(("all steps", np.array(summary["overall"]["mean_doi"])))
    n = trace.n_agents
    size = 1.2 + 0.35 * n
    fig = Figure(figsize=(size * len(items), size + 0.6), dpi=120)
    for i, (label, m) in enumerate(items):
        ax = fig.add_subplot(1, len(items), i + 1)
        im = ax.imshow(m, vmin=0.0, vmax=max(1e-9, float(trace.doi.max())), cmap="viridis")
        steps = int((labels == label).sum()) if label in summary["postures"] else len(trace)
        ax.set_title(f"{label} ({steps} steps)", fontsize=9)
        ax.set_xticks(range(n), names, rotation=90, fontsize=7)
        ax.set_yticks(range(n), names if i == 0 else [""] * n, fontsize=7)
        ax.set_xlabel("j (attended)", fontsize=8)
        if i == 0:
            ax.set_ylabel("i (attending)", fontsize=8)
        if n <= 8:
            for (r, c), v in np.ndenumerate(m):
                ax.text(c, r, f"{v:.2f}", ha="center", va="center", fontsize=6, color="w")
    fig.colorbar(im, ax=fig.axes, shrink=0.7, label="DoI w_ij")
    fig.savefig(path, bbox_inches="tight")


def _over_time(trace: Trace, labels: np.ndarray, path: Path, *, steps: int, top: int = 5) -> None:
    from matplotlib.figure import Figure

    ep = np.flatnonzero(trace.episode == 0)[:steps]
    doi, lab = trace.doi[ep], labels[ep]
    n = trace.n_agents
    off = doi.mean(axis=0) * (1 - np.eye(n))
    order = np.dstack(np.unravel_index(np.argsort(-off, axis=None), off.shape))[0]
    links = [(int(i), int(j)) for i, j in order[:top] if off[i, j] > 0]
    t = np.arange(len(doi)) * trace.dt
    fig = Figure(figsize=(9, 3.4), dpi=120)
    ax = fig.add_subplot(1, 1, 1)
    for label, start, stop in segments(lab, np.zeros(len(lab), dtype=int)):
        ax.axvspan(
            t[start], t[stop - 1] + trace.dt, color=_POSTURE_COLOURS[label], alpha=0.15, lw=0
        )
    for i, j in links:
        name_i, name_j = trace.joint_names[i], trace.joint_names[j]
        ax.plot(t, doi[:, i, j], lw=1.2, label=f"{i}:{name_i} -> {j}:{name_j}")
    if not links:
        ax.text(
            0.5,
            0.5,
            "no links: the DoI matrix is the identity",
            transform=ax.transAxes,
            ha="center",
        )
    from matplotlib.patches import Patch

    handles, _ = ax.get_legend_handles_labels()
    handles += [Patch(color=_POSTURE_COLOURS[k], alpha=0.3, label=k) for k in ORDER if k in lab]
    ax.legend(handles=handles, fontsize=7, loc="upper right", ncol=2)
    ax.set_xlabel(f"time in episode 0 (s), first {len(ep)} steps")
    ax.set_ylabel("DoI w_ij")
    ax.set_title(f"strongest links along episode 0 ({trace.env_id})", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)


def _write_video(frames: list[np.ndarray], fps: float, out: Path) -> list[str]:
    """``episode.gif`` always; ``episode.mp4`` where imageio has an ffmpeg or PyAV backend."""
    notes = []
    images = [Image.fromarray(f) for f in frames]
    images[0].save(
        out / "episode.gif",
        save_all=True,
        append_images=images[1:],
        duration=round(1000 / fps),
        loop=0,
    )
    import importlib.util

    if not any(importlib.util.find_spec(m) for m in ("imageio_ffmpeg", "av")):
        return ["no episode.mp4: no video encoder (pip install imageio-ffmpeg for one)"]
    try:
        import imageio.v3 as iio

        h, w = frames[0].shape[:2]
        ph, pw = -h % 16, -w % 16  # H.264 macro blocks: pad with the edge, no resampling
        padded = np.stack([np.pad(f, ((0, ph), (0, pw), (0, 0)), mode="edge") for f in frames])
        iio.imwrite(out / "episode.mp4", padded, fps=fps, codec="libx264")
    except Exception as err:  # noqa: BLE001 - a broken encoder must not cost the report
        (out / "episode.mp4").unlink(missing_ok=True)
        notes.append(f"no episode.mp4: the video encoder failed ({type(err).__name__}: {err})")
    return notes


def write_report(
    out: Path,
    trace: Trace,
    labels: np.ndarray,
    *,
    model: mujoco.MjModel,
    view: Any,
    style: GraphStyle,
    info: dict[str, Any],
    gif_steps: int = 300,
    stride: int = 2,
) -> dict[str, Any]:
    """Write every file into the (existing, empty) folder ``out``; returns the summary."""
    summary = summarize(trace, labels, style, info=info)
    render = _Renderer(view, model, trace, style)
    reps = representative_steps(labels, trace.episode)
    (out / "frames").mkdir()
    images = {}
    for label, t in reps.items():
        caption = f"{label}: episode {trace.episode[t]}, t = {trace.step[t] * trace.dt:.2f} s"
        images[label] = render(t, caption)
        Image.fromarray(images[label]).save(out / "frames" / f"{label}.png")
    method = info.get("method", "?")
    _panel(
        images,
        f"{trace.env_id}, doi={method}: the coordination graph per posture "
        f"(links: {style.describe()})",
        out / "postures.png",
    )
    ep0 = np.flatnonzero(trace.episode == 0)[: max(1, gif_steps)][:: max(1, stride)]
    frames = [
        render(int(t), f"{labels[t]}  t = {trace.step[t] * trace.dt:.2f} s", legend=True)
        for t in ep0
    ]
    summary["notes"] = list(summary.get("notes", [])) + _write_video(
        frames, fps=1.0 / (trace.dt * max(1, stride)), out=out
    )
    _heatmaps(trace, labels, summary, out / "doi_heatmaps.png")
    _over_time(trace, labels, out / "doi_over_time.png", steps=max(1, gif_steps))
    written = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())
    summary["files"] = [*written, "summary.json"]
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary
