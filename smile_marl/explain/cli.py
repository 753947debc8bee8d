"""``smile-explain RUN_DIR``: the coordination graph of a trained run, drawn on the moving robot.

Loads the run's checkpoint, rolls out the deterministic policy for ``--episodes`` episodes
(episode ``k`` from ``reset(seed=SEED + k)``), segments postures from foot contacts and the
torso's velocity, and writes into ``--out`` (default ``RUN_DIR/explain``) the files listed in
:mod:`smile_marl.explain.report`. Headless machines render with ``MUJOCO_GL=egl`` (set here when
no display is present and EGL is installed); without any OpenGL the frames are a matplotlib
schematic, and the command says so.

Everything is written to a temporary folder beside ``--out`` and moved into place at the end: a
failure leaves nothing behind, and files of an earlier explanation are replaced only by a
complete new one.
"""

from __future__ import annotations

import argparse
import ctypes.util
import os
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any

__all__ = ["explain", "main"]

_GL_FLAG = "_SMILE_EXPLAIN_GL_CHOSEN"
_LARGEST = {"width": 4096, "height": 4096, "episodes": 1000}  # pixels; a frame is width × height


def explain(
    run_dir: str | Path,
    *,
    out: str | Path | None = None,
    episodes: int = 1,
    seed: int = 0,
    checkpoint: str | Path | None = None,
    threshold: float | None = None,
    renderer: str = "auto",
    gif_steps: int = 300,
    stride: int = 2,
    width: int = 480,
    height: int = 320,
    max_steps: int | None = None,
    colours: dict[str, str] | None = None,
    plugins: list[str] | None = None,
    log: Any = print,
) -> dict[str, Any]:
    """The Python API behind ``smile-explain``; returns the summary written to ``summary.json``.

    Raises:
        ValueError: a bad argument, a run dir without a checkpoint, a checkpoint of another robot
            or method, or an output folder that cannot be written; nothing is written then.
    """
    from smile_marl.algos.trained import load_trained
    from smile_marl.explain.graph import GraphStyle
    from smile_marl.explain.postures import segment
    from smile_marl.explain.report import write_report
    from smile_marl.explain.trace import record
    from smile_marl.explain.views import make_view, plane_axes

    for name, value, low in (
        ("episodes", episodes, 1),
        ("gif_steps", gif_steps, 1),
        ("stride", stride, 1),
        ("width", width, 64),
        ("height", height, 64),
    ):
        high = _LARGEST.get(name)
        if not isinstance(value, int) or isinstance(value, bool) or value < low:
            raise ValueError(f"{name}: expected an int >= {low}, got {value!r}")
        if high is not None and value > high:
            raise ValueError(f"{name}: expected an int in [{low}, {high}], got {value!r}")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise ValueError(f"seed: expected a non-negative int, got {seed!r}")
    if max_steps is not None and (not isinstance(max_steps, int) or max_steps < 1):
        raise ValueError(f"max_steps: expected an int >= 1 or None, got {max_steps!r}")
    if renderer not in ("auto", "gl", "schematic"):
        raise ValueError(f"renderer: expected 'auto', 'gl' or 'schematic', got {renderer!r}")
    style = GraphStyle(threshold=threshold, **(colours or {}))

    run = load_trained(run_dir, checkpoint=checkpoint, plugins=plugins)
    out = Path(out) if out is not None else Path(run_dir) / "explain"
    if out.is_symlink():
        raise ValueError(
            f"--out {str(out)!r}: a symbolic link (never followed: the files would land where "
            "it points); remove it or name another folder"
        )
    staging, created = _staging_folder(out)
    try:
        kind = type(run.coordination).graph_kind
        notes = _method_notes(run.method, kind=kind, single_agent=run.group == "robot")
        for note in notes:
            log(f"smile-explain: {note}")
        log(f"smile-explain: rolling out {episodes} episode(s) of {run.env_id} (doi={run.method})")
        trace = record(run, episodes=episodes, seed=seed, max_steps=max_steps)
        import smile_marl

        env = smile_marl.make(run.env_id, **run.settings.env_kwargs)
        model, robot = env.model, env.robot.name
        labels = segment(trace, robot)
        view, reason = make_view(
            renderer, model, axes=plane_axes(trace.body_pos), width=width, height=height
        )
        if reason:
            notes.append(f"schematic frames (matplotlib): {reason}")
            log(f"smile-explain: {notes[-1]}")
        std = float(trace.doi.std(axis=0).mean())
        learned = run.group == "joint" and kind == "learned"
        if learned and std < 1e-3:
            notes.append(
                f"the DoI barely changes with the state (mean std over steps {std:.2g}): the "
                "learned graph is close to a fixed one"
            )
            log(f"smile-explain: {notes[-1]}")
        if kind == "running":
            notes.append(
                f"doi={run.method}: the DoI is a running estimate per training batch, fixed "
                "during a rollout: the graph is the same in every posture"
            )
        elif kind == "static":
            notes.append(
                f"doi={run.method}: the DoI is learned but the same for every state: the graph "
                "is the same in every posture"
            )
        info = {
            "run_dir": str(Path(run_dir)),
            "checkpoint": str(run.checkpoint_path),
            "method": run.method,
            "frames_trained": run.frames,
            "renderer": view.kind,
            "notes": notes,
        }
        try:
            summary = write_report(
                staging,
                trace,
                labels,
                model=model,
                view=view,
                style=style,
                info=info,
                gif_steps=gif_steps,
                stride=stride,
            )
        finally:
            view.close()
            env.close()
        _publish(staging, out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        if created is not None:
            shutil.rmtree(created, ignore_errors=True)
        raise
    for label, p in summary["postures"].items():
        focus = p["most_attended"]
        who = f"{focus['agent']} ({focus['joint']})" if focus else "none"
        if focus and focus["tied_with"]:
            who += f" +{len(focus['tied_with'])} tied"
        log(
            f"  {label:9s} {p['steps']:5d} steps  most attended: {who:22s} links: "
            f"{p['links']['bidirectional']} both ways, {p['links']['one_way']} one way"
        )
    returns = ", ".join(f"{e['return']:.1f}" for e in summary["episodes"])
    log(f"smile-explain: returns {returns}; files in {out}")
    return summary


def _method_notes(method: str, *, kind: str, single_agent: bool) -> list[str]:
    if single_agent or kind == "none":
        what = "a single-agent run" if single_agent else f"doi={method}"
        return [f"{what}: the agents do not coordinate; the graph is empty (DoI = identity)"]
    return []


def _staging_folder(out: Path) -> tuple[Path, Path | None]:
    """A fresh temporary folder where ``out`` will be, and the first folder this had to create
    (removed again on failure); or a ValueError saying why not."""
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {str(out)!r}: exists and is not a folder")
    parent = out if out.is_dir() else out.parent
    created = None
    missing = parent
    while not missing.exists():
        created, missing = missing, missing.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        return Path(tempfile.mkdtemp(prefix=".smile-explain-", dir=parent)), created
    except OSError as err:
        if created is not None:
            shutil.rmtree(created, ignore_errors=True)
        msg = err.strerror or str(err)
        raise ValueError(f"--out {str(out)!r}: cannot write there ({msg})") from None


def _publish(staging: Path, out: Path) -> None:
    """Move the finished files into ``out`` (new folder: one rename)."""
    umask = os.umask(0)
    os.umask(umask)
    for path in (staging, *staging.rglob("*")):  # mkdtemp made the folder private (0700)
        if path.is_dir():
            path.chmod(0o777 & ~umask)
    if not out.exists():
        staging.rename(out)
        return
    for item in staging.iterdir():
        target = out / item.name
        if target.is_dir() and not target.is_symlink():
            shutil.rmtree(target)
        item.replace(target)
    staging.rmdir()


def _choose_gl() -> None:
    """Headless Linux with EGL (or OSMesa) and MUJOCO_GL unset: re-run with it set, since MuJoCo
    picks its OpenGL backend when first imported."""
    if os.environ.get("MUJOCO_GL") or os.environ.get(_GL_FLAG) or sys.platform != "linux":
        return
    if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return
    for backend, lib in (("egl", "EGL"), ("osmesa", "OSMesa")):
        if ctypes.util.find_library(lib):
            env = {**os.environ, "MUJOCO_GL": backend, _GL_FLAG: "1"}
            if backend == "osmesa":
                env.setdefault("PYOPENGL_PLATFORM", "osmesa")
            from smile_marl.runs.processes import python_command

            argv = python_command("smile_marl.explain", *sys.argv[1:])  # never the cwd's code
            os.execve(sys.executable, argv, env)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="smile-explain",
        description="Draw a trained run's coordination graph on the moving robot: posture "
        "panel, GIF, DoI heatmaps, DoI over time and a JSON summary.",
    )
    p.add_argument("run_dir", help="a smile-train run dir (config.yaml + checkpoint.pt)")
    p.add_argument("--out", help="output folder (default: RUN_DIR/explain)")
    p.add_argument("--episodes", type=int, default=1, help="episodes to roll out (default 1)")
    p.add_argument("--seed", type=int, default=0, help="episode k uses seed SEED + k (default 0)")
    p.add_argument("--checkpoint", help="another checkpoint of this run (default: its own)")
    p.add_argument(
        "--threshold",
        type=float,
        default=None,
        help="DoI at or above which i -> j is a link (default: an even share of the row's support)",
    )
    p.add_argument("--renderer", choices=("auto", "gl", "schematic"), default="auto")
    p.add_argument("--gif-steps", type=int, default=300, help="steps of episode 0 in the GIF")
    p.add_argument("--stride", type=int, default=2, help="GIF frame every STRIDE steps")
    p.add_argument("--width", type=int, default=480)
    p.add_argument("--height", type=int, default=320)
    p.add_argument("--max-steps", type=int, default=None, help="cut episodes at this length")
    p.add_argument("--bidirectional-color", default="#1f77b4", metavar="#RRGGBB")
    p.add_argument("--one-way-color", default="#ff7f0e", metavar="#RRGGBB")
    p.add_argument("--focus-color", default="#d62728", metavar="#RRGGBB")
    p.add_argument(
        "--plugin",
        action="append",
        default=[],
        metavar="MODULE_OR_FILE",
        help="import this plugin first (the run's own DoI method or learning rule); repeatable. "
        "A run dir's config names its plugins, but they are imported only when you say so",
    )
    return p


def main(argv: list[str] | None = None) -> None:
    """The ``smile-explain`` console script."""
    if argv is None:
        _choose_gl()
    args = _parser().parse_args(argv)
    from smile_marl.errors import exit_on_user_error

    with exit_on_user_error("smile-explain"):
        _explain_or_say_why(args)


def _explain_or_say_why(args: argparse.Namespace) -> None:
    try:
        explain(
            args.run_dir,
            out=args.out,
            episodes=args.episodes,
            seed=args.seed,
            checkpoint=args.checkpoint,
            threshold=args.threshold,
            renderer=args.renderer,
            gif_steps=args.gif_steps,
            stride=args.stride,
            width=args.width,
            height=args.height,
            max_steps=args.max_steps,
            plugins=args.plugin,
            colours={
                "bidirectional": args.bidirectional_color,
                "one_way": args.one_way_color,
                "focus": args.focus_color,
            },
        )
    except RuntimeError as err:  # no usable renderer and the like: the user's to fix, too
        raise ValueError(str(err)) from None


if __name__ == "__main__":
    main()
