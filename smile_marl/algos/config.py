"""A ``smile-train`` config validated against its schemas, and the one place that derives
dependent values.

:func:`derive` turns a composed Hydra config (or a run dir's saved one) into a
:class:`RunSettings` (:class:`OnPolicySettings`, alias ``TrainSettings``, for the rules of the
on-policy loop), raising one ValueError that names the key and what was expected for anything
wrong, before any work starts. Each section is checked by its schema: the top-level keys, ``env``,
``doi``, ``logger`` and ``collector`` by :mod:`smile_marl.algos.run_configs`, ``algo`` by the
learning rule's own (:mod:`smile_marl.algos.rule_configs`, or a plugin's), ``doi.kwargs`` by the
DoI method's config dataclass. What spans sections is checked here: a registered robot, method
and rule, the view against the method and the rule, a logger's package, Ray for
``collector=ray``, the robot's arguments (by building it) and the method's against the robot.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from smile_marl.algos import rules
from smile_marl.algos.rule_configs import OnPolicyConfig
from smile_marl.algos.run_configs import (
    CollectorConfig,
    DoIConfig,
    EnvConfig,
    LoggerConfig,
    TopConfig,
    doi_kwargs_fields,
)
from smile_marl.algos.schema import suggest, to_plain, validate
from smile_marl.algos.settings import (
    CollectorSettings,
    OnPolicySettings,
    RunSettings,
    TrainSettings,
)
from smile_marl.runs.legacy import MOVED

__all__ = [
    "CONFIG_DIR",
    "SECTIONS",
    "CollectorSettings",
    "OnPolicySettings",
    "RunSettings",
    "Sections",
    "TrainSettings",
    "check_doi_keys",
    "check_sections",
    "derive",
]

# The Hydra config tree ships inside the package (package data), so that a wheel trains; the
# repository's top-level ``configs`` is a link to it.
CONFIG_DIR = Path(__file__).resolve().parents[1] / "configs"
#: the sections of a config and their schemas (``algo``'s is the rule's)
SECTIONS: dict[str, Any] = {
    "env": EnvConfig, "doi": DoIConfig, "algo": None, "logger": LoggerConfig,
    "collector": CollectorConfig,
}  # fmt: skip
LOGGER_PACKAGES = {"wandb": "wandb", "tensorboard": "tensorboard"}  # backend: the module it needs


def _fail(key: str, expected: str, got: Any) -> ValueError:
    return ValueError(f"config {key}: expected {expected}, got {got!r}")


def _top(plain: dict[str, Any]) -> TopConfig:
    """The top-level keys, checked by :class:`TopConfig` (the sections are checked apart)."""
    top = {k: v for k, v in plain.items() if k not in SECTIONS and k != "hydra"}
    return validate(TopConfig, top, "")


def _section(plain: dict[str, Any], name: str, schema: type) -> Any:
    node = plain.get(name)
    if node is None:
        raise ValueError(f"config {name}: missing (is the config group complete?)")
    return validate(schema, node, name, moved=MOVED)  # a key at its 0.1 place: named


def _rule(plain: dict[str, Any]) -> rules.LearningRule:
    algo = plain.get("algo")
    if not isinstance(algo, dict):
        raise ValueError("config algo: missing (is the config group complete?)")
    loss = algo.get("loss")
    if not isinstance(loss, str) or not loss:
        raise _fail("algo.loss", "the name of a learning rule (smile_marl.algos.rules)", loss)
    return rules.get_rule(loss)


def _collector(c: CollectorConfig, *, rule: rules.LearningRule, plugins: list[str]) -> Any:
    if c.name == "local":
        return CollectorSettings()
    if not rule.on_policy:
        raise _fail("collector", f"local with algo.loss={rule.name} (it collects in its own "
                    "loop; collector=ray goes with the on-policy rules)", c.name)  # fmt: skip
    if importlib.util.find_spec("ray") is None:
        raise ValueError(
            "config collector: collector=ray needs Ray, which is not installed (pip install "
            "'smile-marl[train,ray]'); or use collector=local"
        )
    files = [p for p in plugins if p.endswith(".py")]
    if files:
        raise ValueError(
            f"config plugins: {files} with collector=ray: Ray's workers import a plugin by its "
            "module name, never from a .py path; install it as a module (pip install -e your "
            "package) and name it (plugins=[my_package.my_plugin]), or use collector=local"
        )
    return CollectorSettings(c.name, c.workers, c.cpus_per_worker, c.address)


def _on_policy(a: OnPolicyConfig, total: int) -> dict[str, Any]:
    """The on-policy group's settings, flat, and what derives from them."""
    if total < a.frames_per_batch:
        raise _fail("total_frames", f">= algo.frames_per_batch={a.frames_per_batch} (one "
                    "iteration)", total)  # fmt: skip
    own = {f.name: getattr(a, f.name) for f in dataclasses.fields(OnPolicyConfig)}
    for key in ("loss", "eval", "checkpoint_every", "model"):
        own.pop(key)
    model = a.model
    return {
        **own,
        "hidden": tuple(model.hidden),
        "activation": model.activation,
        "share_params": model.share_params,
        "init_log_std": model.init_log_std,
        "critic": model.critic,
        "steps_per_batch": a.frames_per_batch // a.num_envs,
        "iterations": math.ceil(total / a.frames_per_batch),
        "minibatches": a.frames_per_batch // a.minibatch_size,
    }


@dataclass(frozen=True)
class Sections:
    """A config's sections, each its schema's instance (:func:`check_sections`)."""

    top: TopConfig
    env: EnvConfig
    doi: DoIConfig
    logger: LoggerConfig
    collector: CollectorConfig
    rule: rules.LearningRule
    algo: Any  # the rule's schema's instance
    logger_node: dict[str, Any]  # the logger section as written (what the logger reads)


def check_sections(cfg: Any) -> Sections:
    """Every section of ``cfg`` (a composed config, a run dir's saved one, or plain data)
    checked against its schema (the rule's for ``algo``): keys, types, bounds. Nothing is
    built; :func:`derive` then checks what spans sections."""
    plain = to_plain(cfg)
    if not isinstance(plain, dict):
        raise ValueError(f"config: expected a mapping of settings, got {type(plain).__name__}")
    top = _top(plain)
    env = _section(plain, "env", EnvConfig)
    doi = _section(plain, "doi", DoIConfig)
    logger = _section(plain, "logger", LoggerConfig)
    collector = _section(plain, "collector", CollectorConfig)
    rule = _rule(plain)
    algo = _section(plain, "algo", rule.schema)
    return Sections(top, env, doi, logger, collector, rule, algo, dict(plain["logger"]))


def derive(cfg: Any) -> RunSettings:
    """Validate the composed config (a DictConfig or nested dict) against its schemas and
    derive dependent values: :class:`OnPolicySettings` for a rule of the on-policy loop, else
    :class:`RunSettings` (with ``algo``, the rule's group as its schema's instance)."""
    import smile_marl
    from smile_marl import coordination
    from smile_marl.cpus import available_cpus

    sections = check_sections(cfg)
    top, env, doi, logger = sections.top, sections.env, sections.doi, sections.logger
    collector, rule, algo = sections.collector, sections.rule, sections.algo

    if env.id not in smile_marl.registered_ids():
        raise _fail("env.id", f"one of {smile_marl.registered_ids()}", env.id)
    if doi.method not in coordination.METHODS:
        raise _fail("doi.method", f"one of {sorted(coordination.METHODS)}", doi.method)
    method_cls = coordination.METHODS[doi.method]
    if env.view == "robot" and method_cls.graph_kind != "none":
        raise _fail("doi", "none with env.view=robot (one agent for the whole robot: nothing "
                    "to coordinate)", doi.method)  # fmt: skip
    if env.view == "robot" and env.partition != "joints":
        raise _fail("env.partition", "joints with env.view=robot (one agent for the whole "
                    "robot)", env.partition)  # fmt: skip
    if env.view not in rule.views:
        raise ValueError(
            f"config env.view: expected {' or '.join(rule.views)} with algo={rule.name} "
            f"({rule.description}), got {env.view!r}"
        )
    device = top.device
    if device != "cpu":
        import torch

        if device == "auto":
            device = "cuda" if torch.cuda.is_available() else "cpu"
        elif not torch.cuda.is_available():
            raise _fail("device", "'auto' or 'cpu' (no CUDA device is available)", "cuda")
    package = LOGGER_PACKAGES.get(logger.backend)
    if package is not None and importlib.util.find_spec(package) is None:
        raise ValueError(
            f"config logger: backend {logger.backend} needs the {package} package, which is "
            f"not installed (pip install {package}); or use logger=csv"
        )
    env_kwargs = dict(env.kwargs)
    if env.partition != "joints":  # the robot's argument
        env_kwargs["partition"] = env.partition
    on_policy = isinstance(algo, OnPolicyConfig)
    settings = (OnPolicySettings if on_policy else RunSettings)(
        env_name=env.name,
        env_id=env.id,
        view=env.view,
        env_kwargs=env_kwargs,
        loss=rule.name,
        threads=available_cpus() if top.threads == "auto" else top.threads,
        max_cycles=env.max_cycles,
        gamma=env.gamma,
        method=doi.method,
        doi_kwargs=dict(doi.kwargs),
        total_frames=top.total_frames,
        seed=top.seed,
        device=device,
        logger=sections.logger_node,
        eval_episodes=algo.eval.episodes,
        eval_every=algo.eval.every,
        checkpoint_every=algo.checkpoint_every,
        resume=top.resume,
        overwrite=top.overwrite,
        progress=top.progress,
        collector=_collector(collector, rule=rule, plugins=top.plugins),
        algo=algo,
        metrics=(*rule.metrics, *method_cls.metrics),
        **(_on_policy(algo, top.total_frames) if on_policy else {}),
        **(
            {"build_loss": rule.build_loss, "policy_update": rule.policy_update}
            if on_policy
            else {}
        ),
    )
    if on_policy and settings.collector.workers > 1:
        workers = settings.collector.workers
        if algo.num_envs % workers:
            raise _fail("algo.num_envs", f"a multiple of collector.workers={workers}",
                        algo.num_envs)  # fmt: skip
    _check_against_robot(settings, method_cls)
    return settings


def check_doi_keys(method: str, kwargs: dict[str, Any]) -> None:
    """Every key of ``doi.kwargs`` a field of the method's config dataclass (but those the robot
    gives), else one line with the likely ones."""
    from smile_marl import coordination

    config_cls = coordination.config_class(method)  # (torch-free for a shipped method)
    if config_cls is None:
        raise _fail("doi.method", f"one of {coordination.method_names()}", method)
    allowed = doi_kwargs_fields(config_cls)
    for key in kwargs:
        if key not in allowed:
            close = suggest(key, allowed)
            hint = f"; did you mean {' or '.join(f'doi.kwargs.{c}' for c in close)}?"
            raise ValueError(
                f"config doi.kwargs.{key}: unknown setting of doi={method}"
                + (hint if close else f"; its settings: {allowed}")
            )


def _check_against_robot(s: RunSettings, method_cls: Any) -> None:
    """Build the robot (its arguments checked by the env) and the DoI method's config dataclass
    (its arguments checked against the robot: ``top_k`` ≤ agents − 1, …), before any work."""
    import smile_marl

    try:
        env = smile_marl.make(s.env_id, **s.env_kwargs)
    except ValueError as err:  # a partition that names no joint of this robot, ...
        text = str(err)
        where = "env." if text.startswith("partition") else "env: "
        raise ValueError(f"config {where}{text}") from None
    config_cls = method_cls.config_cls
    check_doi_keys(s.method, s.doi_kwargs)
    n_agents = len(env.possible_agents)
    try:
        kwargs = method_cls.from_env(
            s.doi_kwargs,
            n_agents=n_agents,
            action_dim=env.action_width if s.view == "joints" else n_agents,
            adjacency=env.agent_adjacency,
        )
        config_cls(
            n_agents=n_agents,
            local_dim=env.layout.local_dim,
            global_dim=env.layout.global_dim,
            **kwargs,
        )
    except (ValueError, TypeError) as err:
        raise ValueError(f"config doi.kwargs: {err}") from None
