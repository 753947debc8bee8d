"""A trained ``smile-train`` run, loaded back from its run dir for acting (no training state).

:func:`load_trained` reads ``config.yaml`` and ``checkpoint.pt`` and rebuilds the policy (with its
coordination module) and the frozen observation normaliser exactly as the trainer built them;
:meth:`TrainedRun.act` maps one robot's observations to its deterministic (mean) joint actions and
the DoI matrix the coordination module used::

    run = load_trained("runs/halfcheetah__apodt__0")
    env = smile_marl.make(run.env_id)
    obs, _ = env.reset(seed=0)
    actions, doi = run.act(obs, env.state())   # {agent: (1,)}, [n, n]

Every problem (no checkpoint, a checkpoint of another robot or method, a config that no longer
validates) is a ValueError naming the file and what was expected, raised before anything is built.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from smile_marl.errors import first_line

__all__ = ["TrainedRun", "load_trained"]


@dataclass
class TrainedRun:
    """The acting half of a run: settings, policy, normaliser. Build with :func:`load_trained`."""

    run_dir: Path
    checkpoint_path: Path
    settings: Any  # smile_marl.algos.config.TrainSettings
    policy: Any  # the ProbabilisticActor (coordination module inside)
    normalizer: Any  # a frozen RunningNorm, or None
    agents: list[str]
    group: str
    frames: int
    coordination: Any = None  # the policy's coordination module and Gaussian head, for act()
    head: Any = None

    @property
    def env_id(self) -> str:
        return self.settings.env_id

    @property
    def method(self) -> str:
        """The ``doi`` method, or the loss (``"ppo"``, ``"a2c"``, ``"reinforce"``) of a
        single-agent (``env.view=robot``) run."""
        return self.settings.method if self.settings.view == "joints" else self.settings.loss

    def act(
        self, observations: dict[str, np.ndarray], state: np.ndarray
    ) -> tuple[dict[str, np.ndarray], np.ndarray]:
        """Deterministic actions for one robot and the DoI matrix ``[n, n]`` behind them.

        ``observations`` is the PettingZoo env's ``{agent: obs}``, ``state`` its ``state()``. For a
        single-agent run the DoI is ``[[1.0]]`` and there is one action for the whole robot, split
        back over the joints.
        """
        import torch

        obs, st = self._inputs(observations, state)
        with torch.no_grad():
            if self.normalizer is not None:
                obs, st = self.normalizer.normalize(0, obs), self.normalizer.normalize(1, st)
            # The policy's deterministic action is its Gaussian's mean: the coordination module
            # and the head, called directly (the TensorDict path costs ~15x more per step).
            enhanced, doi = self.coordination.coordinate(obs)
            out = self.head(enhanced)  # PPO's Gaussian (loc, scale), or an off-policy actor's
            loc = out[0] if isinstance(out, tuple) else out
        return self._outputs(loc, doi)

    def act_reference(
        self, observations: dict[str, np.ndarray], state: np.ndarray
    ) -> tuple[dict[str, np.ndarray], np.ndarray]:
        """:meth:`act` through the full TorchRL policy (TensorDict, exploration type): slower,
        the same result; kept to check :meth:`act`."""
        import torch
        from tensordict import TensorDict
        from torchrl.envs import ExplorationType, set_exploration_type

        obs, st = self._inputs(observations, state)
        td = TensorDict({(self.group, "observation"): obs, "state": st}, batch_size=[1])
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            if self.normalizer is not None:
                td = self.normalizer._call(td)
            td = self.policy(td)
        return self._outputs(td.get((self.group, "action")), td.get((self.group, "doi")))

    def _inputs(self, observations: dict[str, np.ndarray], state: np.ndarray) -> tuple[Any, Any]:
        import torch

        missing = [a for a in self.agents if a not in observations]
        if missing:
            raise ValueError(f"observations: missing agent(s) {missing}; expected {self.agents}")
        st = torch.as_tensor(np.asarray(state, dtype=np.float32))[None]
        if self.group == "robot":
            return st[:, None, :], st
        return torch.as_tensor(np.stack([observations[a] for a in self.agents]))[None], st

    def _outputs(self, action: Any, doi: Any) -> tuple[dict[str, np.ndarray], np.ndarray]:
        a = action[0].reshape(-1).numpy().astype(np.float32)
        w = len(a) // len(self.agents)  # 1 per joint; a partition's groups are wider
        actions = {k: a[i * w : (i + 1) * w] for i, k in enumerate(self.agents)}
        return actions, doi[0].numpy().astype(np.float64)


def load_trained(
    run_dir: str | Path,
    *,
    checkpoint: str | Path | None = None,
    plugins: list[str] | None = None,
) -> TrainedRun:
    """Load the policy of the run in ``run_dir`` (its ``checkpoint.pt``, or ``checkpoint``).

    ``plugins``: modules or ``.py`` files to import first (:mod:`smile_marl.plugins`), for a run
    of a DoI method or learning rule of your own. The ones its ``config.yaml`` names are never
    imported by themselves: that would run code named by whoever wrote the run dir.

    Raises:
        ValueError: ``run_dir`` is not a run dir (no ``config.yaml`` / no checkpoint), or the
            checkpoint belongs to another robot or method than the run's config, or does not fit
            the policy the config builds.
    """
    from smile_marl.algos.build import build_modules, make_batched_env, observation_norm
    from smile_marl.algos.config import derive
    from smile_marl.algos.rules import get_rule, rule_names
    from smile_marl.plugins import load_plugins
    from smile_marl.runs.checkpoint import load_checkpoint
    from smile_marl.runs.legacy import legacy_reason, refusal
    from smile_marl.runs.run_config import read_config

    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ValueError(f"run dir {str(run_dir)!r}: not a folder")
    config_path = run_dir / "config.yaml"
    if not config_path.is_file():
        raise ValueError(
            f"run dir {str(run_dir)!r}: no config.yaml; expected a folder written by smile-train"
        )
    ckpt_path = Path(checkpoint) if checkpoint is not None else run_dir / "checkpoint.pt"
    if not ckpt_path.is_file():
        raise ValueError(
            f"run dir {str(run_dir)!r}: no checkpoint at {str(ckpt_path)!r}; train first "
            "(smile-train run_dir=...) or pass the checkpoint's path"
        )
    load_plugins(plugins, where="plugins")
    saved = read_config(config_path)
    legacy = legacy_reason(saved)
    if legacy is not None:
        raise ValueError(f"run config {str(config_path)!r}: {refusal(legacy, run_dir)}")
    try:
        s = derive(saved)  # an absent key is at its schema's default
        get_rule(s.loss)
    except ValueError as err:
        if str(err).startswith("run config "):
            raise
        named = saved.get("plugins") if isinstance(saved, dict) else None
        hint = (
            f" (the run used plugins {named}: pass them to import, e.g. smile-explain --plugin)"
            if named and not plugins
            else ""
        )
        raise ValueError(f"run config {str(config_path)!r}: {err}{hint}") from None
    if not get_rule(s.loss).acting_policy:
        readable = [r for r in rule_names() if get_rule(r).acting_policy]
        raise ValueError(
            f"run dir {str(run_dir)!r}: trained with algo={s.loss}, which keeps its own networks; "
            f"load_trained (and smile-explain) read the policies of algo={', '.join(readable)}"
        )
    ck = load_checkpoint(ckpt_path)  # weights_only: a crafted file is refused, never run
    if not isinstance(ck.get("policy"), dict):
        raise ValueError(f"checkpoint {str(ckpt_path)!r}: not a smile-train checkpoint")
    for key, want in (("env_id", s.env_id), ("method", s.method)):
        got = ck.get(key)
        if got != want:
            raise ValueError(
                f"checkpoint {str(ckpt_path)!r}: trained with {key} {got!r}, but the run's "
                f"config.yaml says {want!r}; use the checkpoint of this run"
            )

    # the modules and widths exactly as the trainer derives them (build_modules), for a one-robot
    # batched env of the run's settings
    env = make_batched_env(s, num_envs=1, seed=0)
    build_acting = get_rule(s.loss).build_acting
    if build_acting is None:
        mods = build_modules(s, env)
        policy, coord, head = mods.policy, mods.coordination, mods.head
    else:
        policy, coord, head = build_acting(s, env.engine)
    env.close()
    try:
        policy.load_state_dict(ck["policy"])
    except Exception as err:  # noqa: BLE001 - wrong shapes, wrong types: the same user error
        raise ValueError(
            f"checkpoint {str(ckpt_path)!r}: its policy does not fit the one config.yaml builds "
            f"for {s.env_id} with doi={s.method} ({first_line(err, kind=True)})"
        ) from None
    policy.eval()
    normalizer = None
    if getattr(s, "normalize_observations", False):  # the on-policy rules' setting
        if ck.get("transform") is None:
            raise ValueError(
                f"checkpoint {str(ckpt_path)!r}: no observation statistics, but config.yaml "
                "trains with normalize_observations=true"
            )
        normalizer = observation_norm(env)
        try:
            normalizer.load_state_dict(ck["transform"])
        except Exception as err:  # noqa: BLE001
            raise ValueError(
                f"checkpoint {str(ckpt_path)!r}: observation statistics of another shape "
                f"({first_line(err, kind=True)})"
            ) from None
        normalizer.frozen = True
    return TrainedRun(
        run_dir=run_dir,
        checkpoint_path=ckpt_path,
        settings=s,
        policy=policy,
        normalizer=normalizer,
        agents=list(env.engine.agents),
        group=env.group,
        frames=_frames(ck, ckpt_path),
        coordination=coord,
        head=head,
    )  # (the env was only read: its sizes and agents)


def _frames(ck: dict[str, Any], path: Path) -> int:
    frames = ck.get("frames", 0)
    if not isinstance(frames, int) or isinstance(frames, bool) or frames < 0:
        raise ValueError(f"checkpoint {str(path)!r}: frames must be a whole number >= 0")
    return frames
