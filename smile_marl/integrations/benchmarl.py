"""BenchMARL tasks for the smile envs: MAPPO, IPPO, MADDPG, … of BenchMARL on a robot's joints.

Each task is a robot's batched TorchRL env (:func:`smile_marl.torchrl.make_torchrl_env`: one
``"joint"`` agent group, ``("joint", "observation")`` ``[n, L + G]``, continuous
``("joint", "action")`` ``[n, 1]``, the team reward per agent, and the robot's float32
``"state"`` for centralised critics), vectorised over BenchMARL's ``n_envs_per_worker`` in one
MuJoCo batch call, so no ``SerialEnv`` is needed::

    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig

    from smile_marl.integrations.benchmarl import SmileTask

    experiment = Experiment(
        task=SmileTask.HALFCHEETAH_JOINTS.get_from_yaml(),   # smile/HalfCheetahJoints-v0
        algorithm_config=MappoConfig.get_from_yaml(),
        model_config=MlpConfig.get_from_yaml(),
        critic_model_config=MlpConfig.get_from_yaml(),
        seed=0,
        config=ExperimentConfig.get_from_yaml(),
    )
    experiment.run()

or ``python -m smile_marl.integrations.benchmarl --algorithm mappo --task halfcheetah_joints``.

=========================  ==================================
task                       env id
=========================  ==================================
``HALFCHEETAH_JOINTS``     ``smile/HalfCheetahJoints-v0``
``HOPPER_JOINTS``          ``smile/HopperJoints-v0``
``WALKER2D_JOINTS``        ``smile/Walker2dJoints-v0``
``SWIMMER_JOINTS``         ``smile/SwimmerJoints-v0``
``ANT_JOINTS``             ``smile/AntJoints-v0``
``HUMANOID_JOINTS``        ``smile/HumanoidJoints-v0``
=========================  ==================================

A task's config (``benchmarl_tasks/<task>.yaml`` beside this module, or ``get_task(config=…)``)
holds ``env_id``, ``max_cycles`` (the evaluation rollouts' length too) and ``kwargs`` (the
robot's arguments: ``view``, ``ctrl_cost_weight``, ``state_dtype``, …), checked by
:class:`SmileTaskConfig` with a ValueError naming the key.

BenchMARL pins ``torchrl<0.12``, so it runs beside smile_marl's env adapter (the ``[torchrl]``
extra: torchrl 0.11 to 0.15) and not beside its trainer (the ``[train]`` extra: torchrl ≥ 0.15);
install it in a venv of its own: ``pip install "smile-marl[torchrl]" benchmarl``. Tested with
BenchMARL 1.5.2 on torchrl 0.11 (``tests/integrations/test_benchmarl.py``).
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any

from benchmarl.environments.common import Task, TaskClass
from torchrl.data import Composite
from torchrl.envs import EnvBase

__all__ = ["TASKS_DIR", "SmileTask", "SmileTaskClass", "SmileTaskConfig", "main"]

TASKS_DIR = Path(__file__).resolve().parent / "benchmarl_tasks"


@dataclasses.dataclass
class SmileTaskConfig:
    """A smile task's settings (its YAML file's keys)."""

    env_id: str
    max_cycles: int = 1000
    kwargs: dict[str, Any] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        import smile_marl

        ids = smile_marl.registered_ids()
        if self.env_id not in ids:
            raise ValueError(f"smile task env_id: expected one of {ids}, got {self.env_id!r}")
        cycles = self.max_cycles
        if isinstance(cycles, bool) or not isinstance(cycles, int) or cycles < 1:
            raise ValueError(f"smile task max_cycles: expected an int >= 1, got {cycles!r}")
        if not isinstance(self.kwargs, dict):
            raise ValueError(f"smile task kwargs: expected a mapping, got {self.kwargs!r}")
        for key in ("num_envs", "seed", "device", "max_cycles"):
            if key in self.kwargs:
                raise ValueError(
                    f"smile task kwargs.{key}: set by BenchMARL (or, for max_cycles, by the "
                    "task's own max_cycles); remove it"
                )


def _config(raw: dict[str, Any]) -> dict[str, Any]:
    fields = {f.name for f in dataclasses.fields(SmileTaskConfig)}
    unknown = sorted(set(raw) - fields)
    if unknown:
        raise ValueError(f"smile task {unknown[0]}: unknown key; expected {sorted(fields)}")
    return dataclasses.asdict(SmileTaskConfig(**raw))


class SmileTaskClass(TaskClass):
    """A smile env as a BenchMARL task (continuous actions; no rendering in BenchMARL)."""

    def get_env_fun(
        self, num_envs: int, continuous_actions: bool, seed: int | None, device: Any
    ) -> Callable[[], EnvBase]:
        from smile_marl.torchrl import make_torchrl_env

        if not continuous_actions:
            raise ValueError(f"smile task {self.name}: actions are continuous only")
        cfg = _config(copy.deepcopy(self.config))
        return lambda: make_torchrl_env(
            cfg["env_id"],
            num_envs=num_envs,
            seed=seed,
            device=device,
            max_cycles=cfg["max_cycles"],
            **cfg["kwargs"],
        )

    def supports_continuous_actions(self) -> bool:
        return True

    def supports_discrete_actions(self) -> bool:
        return False

    def has_render(self, env: EnvBase) -> bool:
        return False

    def max_steps(self, env: EnvBase) -> int:
        return int(self.config.get("max_cycles", 1000))

    def group_map(self, env: EnvBase) -> dict[str, list[str]]:
        return dict(env.group_map)

    def observation_spec(self, env: EnvBase) -> Composite:
        spec = env.full_observation_spec_unbatched.clone()
        return Composite({g: spec[g].clone() for g in self.group_map(env)})

    def info_spec(self, env: EnvBase) -> Composite | None:
        return None

    def state_spec(self, env: EnvBase) -> Composite | None:
        return Composite({"state": env.full_observation_spec_unbatched["state"].clone()})

    def action_spec(self, env: EnvBase) -> Composite:
        return env.full_action_spec_unbatched

    def action_mask_spec(self, env: EnvBase) -> Composite | None:
        return None

    @staticmethod
    def env_name() -> str:
        return "smile"


class SmileTask(Task):
    """The smile envs' BenchMARL tasks (configs in :data:`TASKS_DIR`)."""

    HALFCHEETAH_JOINTS = None
    HOPPER_JOINTS = None
    WALKER2D_JOINTS = None
    SWIMMER_JOINTS = None
    ANT_JOINTS = None
    HUMANOID_JOINTS = None

    @staticmethod
    def associated_class() -> type[TaskClass]:
        return SmileTaskClass

    def get_task(self, config: dict[str, Any] | None = None) -> TaskClass:
        if config is None:
            return self.get_from_yaml()
        return SmileTaskClass(name=self.name, config=_config(dict(config)))

    def get_from_yaml(self, path: str | None = None) -> TaskClass:
        """The task with its config from ``path`` (default: :data:`TASKS_DIR`/<task>.yaml)."""
        import yaml

        file = Path(path) if path is not None else TASKS_DIR / f"{self.name.lower()}.yaml"
        raw = yaml.safe_load(file.read_text()) or {}
        raw.pop("defaults", None)
        return self.get_task(config=raw)


_ALGORITHMS = ("mappo", "ippo", "maddpg", "iddpg", "masac", "isac")


def main(argv: list[str] | None = None) -> None:
    """``python -m smile_marl.integrations.benchmarl``: one BenchMARL experiment on a smile task,
    with BenchMARL's default configs and a few overrides (frames, batch, devices, loggers)."""
    from benchmarl import algorithms
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig

    ap = argparse.ArgumentParser(prog="python -m smile_marl.integrations.benchmarl")
    ap.add_argument("--algorithm", default="mappo", choices=_ALGORITHMS)
    ap.add_argument("--task", default="halfcheetah_joints",
                    choices=[t.name.lower() for t in SmileTask])  # fmt: skip
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--frames", type=int, default=1_000_000, help="max_n_frames")
    ap.add_argument("--frames-per-batch", type=int, default=6000)
    ap.add_argument("--envs", type=int, default=10, help="robots per collector (one batch call)")
    ap.add_argument("--minibatch-iters", type=int, default=45)
    ap.add_argument("--minibatch-size", type=int, default=400)
    ap.add_argument("--eval-every", type=int, default=120_000, help="evaluation_interval frames")
    ap.add_argument("--eval-episodes", type=int, default=10)
    ap.add_argument("--save-folder", default=None)
    ap.add_argument("--loggers", default="csv", help="comma-separated: csv, wandb, tensorboard")
    ap.add_argument(
        "--threads", type=int, default=None,
        help="torch threads (default: the CPUs this process may use, as smile-train's threads)",
    )  # fmt: skip
    args = ap.parse_args(argv)
    if args.threads is not None and args.threads < 1:
        ap.error(f"--threads: expected an int >= 1, got {args.threads}")
    import torch

    from smile_marl.cpus import available_cpus

    torch.set_num_threads(args.threads or available_cpus())

    algorithm = getattr(algorithms, f"{args.algorithm.capitalize()}Config").get_from_yaml()
    config = ExperimentConfig.get_from_yaml()
    config.max_n_frames = args.frames
    config.on_policy_collected_frames_per_batch = args.frames_per_batch
    config.off_policy_collected_frames_per_batch = args.frames_per_batch
    config.on_policy_n_envs_per_worker = config.off_policy_n_envs_per_worker = args.envs
    config.on_policy_n_minibatch_iters = args.minibatch_iters
    config.on_policy_minibatch_size = args.minibatch_size
    config.evaluation_interval = args.eval_every
    config.evaluation_episodes = args.eval_episodes
    config.render = False
    config.loggers = [name for name in args.loggers.split(",") if name]
    config.sampling_device = config.train_device = config.buffer_device = "cpu"
    if args.save_folder is not None:
        Path(args.save_folder).mkdir(parents=True, exist_ok=True)
        config.save_folder = args.save_folder
    experiment = Experiment(
        task=SmileTask[args.task.upper()].get_from_yaml(),
        algorithm_config=algorithm,
        model_config=MlpConfig.get_from_yaml(),
        critic_model_config=MlpConfig.get_from_yaml(),
        seed=args.seed,
        config=config,
    )
    experiment.run()
    print(f"benchmarl {args.algorithm} on {args.task}: {experiment.total_frames} frames, "
          f"folder {experiment.folder_name}")  # fmt: skip


if __name__ == "__main__":
    main()
