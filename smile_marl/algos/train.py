"""``smile-train``: train a learning rule on a joint-agent robot (Hydra entry point).

    smile-train                                   # A-PODT on smile/HalfCheetahJoints-v0
    smile-train env=hopper doi=none seed=3 total_frames=1000000
    smile-train run_dir=runs/x resume=true        # continue a killed run to total_frames
    smile-train --cfg job                         # print the composed config

:func:`run` validates the composed config, opens the run dir and hands it to the learning rule
that ``algo=`` names (:mod:`smile_marl.algos.rules`; PPO, A2C and REINFORCE are
:mod:`smile_marl.algos.on_policy`, CEM and DDPG their own modules).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from smile_marl.algos.config import CONFIG_DIR

__all__ = ["CONFIG_DIR", "main", "run"]


# -- the run -----------------------------------------------------------------------------------
def run(cfg: Any) -> dict[str, Any]:
    """Train with the composed config ``cfg``; returns the final evaluation summary.

    Every config error is a ValueError raised before any work starts (the config checked
    against its schemas by :func:`~smile_marl.algos.config.derive`, then the rule's
    ``prepare``); the run dir is then opened for this process alone
    (:func:`smile_marl.runs.run_dir.open_run`: lock, no overwriting, a resume checked against
    the saved run) and released at the end."""
    from smile_marl.algos.config import derive
    from smile_marl.algos.rules import get_rule
    from smile_marl.plugins import load_plugins
    from smile_marl.runs.run_dir import open_run

    load_plugins(cfg.get("plugins") if hasattr(cfg, "get") else None)  # before any name is checked
    s = derive(cfg)
    start = get_rule(s.loss).prepare(cfg, s)  # anything else it checks, before the run dir opens
    opened = open_run(cfg, s)
    try:
        if opened.completed is not None:  # finished, but a kill left its curve out: redrawn
            print(
                f"smile-train: the run in {opened.run_dir} was finished; its learning_curve.png, "
                f"which a kill left out, is drawn (final evaluation return "
                f"{opened.completed['mean']:.1f} ± {opened.completed['std']:.1f})"
            )
            return opened.completed
        return start(opened)
    finally:
        opened.lock.release()


def main() -> None:
    """The ``smile-train`` console script (Hydra: ``smile-train key=value …``, ``--help``)."""
    if not CONFIG_DIR.is_dir():
        raise SystemExit(
            f"smile-train: no configs/ folder at {CONFIG_DIR}: this smile_marl was installed "
            "without its package data; reinstall it (pip install 'smile-marl[train]')"
        )
    import hydra

    from smile_marl.algos.overrides import check_command_line, load_named_plugins
    from smile_marl.errors import exit_on_user_error

    args = sys.argv[1:]
    with exit_on_user_error("smile-train"):
        if not any(a.startswith("-") for a in args):  # a plain run (not --help, --cfg, -m, …)
            check_command_line(args)
        else:
            load_named_plugins([a for a in args if a.lstrip("+").startswith("plugins=")])
    hydra.main(config_path=str(CONFIG_DIR), config_name="config", version_base=None)(_hydra_run)()


def _hydra_run(cfg: Any) -> None:
    from smile_marl.errors import exit_on_user_error, one_line
    from smile_marl.runs.lease import LEASE_LOST_EXIT, LeaseLost

    try:
        with exit_on_user_error("smile-train"):
            run(_with_job_run_dir(cfg))
    except LeaseLost as err:  # another host took the run over: its writer now, not us
        # mid-run: end the progress line first
        print(f"\nsmile-train: {one_line(err)}", file=sys.stderr)
        raise SystemExit(LEASE_LOST_EXIT) from None


def _with_job_run_dir(cfg: Any) -> Any:
    """In a multirun (``smile-train -m``, any Hydra launcher), a job without ``run_dir`` trains
    in its own sweep subdir (``multirun/<date>/<time>/<job number>``, beside the sweep's
    ``multirun.yaml``): one run dir per job, however many start in the same second."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    if cfg.get("run_dir") is not None or not HydraConfig.initialized():
        return cfg
    hc = HydraConfig.get()
    if hc.mode != RunMode.MULTIRUN:
        return cfg
    cfg.run_dir = str(Path(hc.runtime.output_dir).resolve())
    return cfg


if __name__ == "__main__":
    main()
