"""Validation of a ``smile-train`` config and the one place that derives dependent values.

:func:`derive` turns the composed Hydra config into a :class:`RunSettings` (for the on-policy
rules, :class:`OnPolicySettings`, alias ``TrainSettings``), raising one
ValueError that names the key and the allowed values for anything wrong, before any work starts.

The tree: ``env`` (the robot), ``doi`` (the DoI method: ``method`` and its ``kwargs``), ``algo``
(the learning rule's own group: ``loss``, ``eval``, ``checkpoint_every`` and the rule's keys;
for the on-policy rules the collector, PPO, the optimiser, ``predictor_lr`` and ``model``, the
critic choice included), ``logger``, and the top-level run keys.
"""

from __future__ import annotations

import difflib
import functools
import importlib.util
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from smile_marl.runs.legacy import MOVED

__all__ = [
    "COLLECTORS",
    "CONFIG_DIR",
    "LOGGERS",
    "SEED_MAX",
    "CollectorSettings",
    "TrainSettings",
    "check_known_keys",
    "derive",
    "get_int",
    "get_setting",
    "get_widths",
]

# The Hydra config tree ships inside the package (package data), so that a wheel trains; the
# repository's top-level ``configs`` is a link to it.
CONFIG_DIR = Path(__file__).resolve().parents[1] / "configs"

LOGGERS = ("wandb", "tensorboard", "csv", "none")
COLLECTORS = ("local", "ray")
CRITICS = ("decentralized", "centralized")
ACTIVATIONS = ("tanh", "relu", "elu")
DEVICES = ("auto", "cpu", "cuda")
LOGGER_PACKAGES = {"wandb": "wandb", "tensorboard": "tensorboard"}  # backend: the module it needs
SEED_MAX = 2**31 - 1
MAX_FRAMES = 10**11  # a larger total_frames is refused: a typo, not a budget
# Subtrees whose keys are checked elsewhere: the robot's arguments (by the env), the DoI
# method's (by its config dataclass).
FREE_KEYS = ("env.kwargs", "doi.kwargs")


@dataclass(frozen=True)
class CollectorSettings:
    """Where an on-policy run collects (``collector=``): ``local`` (the trainer's process) or
    ``ray`` (``workers`` Ray actors of ``cpus_per_worker`` CPUs on the Ray at ``address``, None:
    a local Ray started for the run)."""

    name: str = "local"
    workers: int = 1
    cpus_per_worker: int = 1
    address: str | None = None


@dataclass(frozen=True, kw_only=True)
class RunSettings:
    """What every learning rule's run needs, validated: the robot, the DoI method, the budget,
    seed, device, threads, logger, evaluation and checkpoints. A rule's own settings are its own
    dataclass from its own config group: :class:`OnPolicySettings` for PPO, A2C and REINFORCE,
    :class:`~smile_marl.algos.cem.CEMSettings`, :class:`~smile_marl.algos.ddpg.DDPGSettings`."""

    env_name: str
    env_id: str
    view: str
    env_kwargs: dict[str, Any]
    max_cycles: int
    gamma: float
    method: str
    loss: str
    doi_kwargs: dict[str, Any]
    total_frames: int
    seed: int
    device: str
    threads: int
    logger: dict[str, Any]
    eval_episodes: int
    eval_every: int  # frames between periodic evaluations (0: only the final one)
    checkpoint_every: int
    resume: bool = False
    overwrite: bool = False
    progress: bool = True
    collector: CollectorSettings = CollectorSettings()

    @property
    def on_policy(self) -> bool:
        """These are :class:`OnPolicySettings` (the config has the on-policy group)."""
        return False


@dataclass(frozen=True, kw_only=True)
class OnPolicySettings(RunSettings):
    """A run of PPO, A2C or REINFORCE: the run's settings and the on-policy group's
    (``configs/algo/ppo.yaml``: collector, loss, optimiser, ``predictor_lr``, ``model`` with the
    critic), with the values derived from them."""

    num_envs: int
    frames_per_batch: int
    epochs: int
    minibatch_size: int
    lr: float
    anneal_lr: bool
    max_grad_norm: float
    clip_epsilon: float
    entropy_coeff: float
    critic_coeff: float
    lmbda: float
    normalize_advantage: bool
    normalize_observations: bool
    scale_rewards: bool
    predictor_lr: float
    hidden: tuple[int, ...]
    activation: str
    share_params: bool
    init_log_std: float
    critic: str
    # derived
    steps_per_batch: int = field(default=0)
    iterations: int = field(default=0)
    minibatches: int = field(default=0)

    @property
    def on_policy(self) -> bool:
        return True


#: what :func:`derive` returns for the on-policy rules (the name the trainer's modules use)
TrainSettings = OnPolicySettings


def _fail(key: str, expected: str, got: Any) -> None:
    raise ValueError(f"config {key}: expected {expected}, got {got!r}")


def _int(cfg: Any, key: str, minimum: int = 1) -> int:
    value = _get(cfg, key)
    if not isinstance(value, int) or isinstance(value, bool) or value < minimum:
        _fail(key, f"an int >= {minimum}", value)
    return int(value)


def _bool(cfg: Any, key: str, default: bool | None = None) -> bool:
    """A boolean setting: ``true`` or ``false`` only (``no``, ``"false"``, 0 are errors)."""
    try:
        value = _get(cfg, key)
    except ValueError:
        if default is None:
            raise
        return default
    if not isinstance(value, bool):
        hint = ""
        if isinstance(value, (str, int)) and str(value).lower() in _FALSY | _TRUTHY:
            hint = f"; write {key}={'true' if str(value).lower() in _TRUTHY else 'false'}"
        raise ValueError(f"config {key}: expected a boolean (true or false), got {value!r}{hint}")
    return value


_TRUTHY = {"yes", "y", "on", "1", "true", "t"}
_FALSY = {"no", "n", "off", "0", "false", "f"}


def _widths(cfg: Any, key: str) -> tuple[int, ...]:
    """A list of positive ints (hidden layer widths)."""
    value = _plain(_get(cfg, key))
    if not isinstance(value, (list, tuple)) or not all(isinstance(h, int) and h > 0 for h in value):
        _fail(key, "a list of positive ints", value)
    return tuple(value)


def _num(
    cfg: Any, key: str, *, low: float = 0.0, high: float = math.inf, open_low: bool = True
) -> float:
    value = _get(cfg, key)
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    ok = ok and (value > low if open_low else value >= low) and value <= high
    if not ok:
        bound = f"{'>' if open_low else '>='} {low}" + (
            f" and <= {high}" if high < math.inf else ""
        )
        _fail(key, f"a finite number {bound}", value)
    return float(value)


def _get(cfg: Any, key: str) -> Any:
    node = cfg
    for part in key.split("."):
        try:
            node = node[part]
        except (KeyError, TypeError, AttributeError):
            raise ValueError(f"config {key}: missing (is the config group complete?)") from None
    return node


def _choice(cfg: Any, key: str, allowed: tuple[str, ...] | list[str]) -> str:
    value = _get(cfg, key)
    if value not in allowed:
        _fail(key, f"one of {list(allowed)}", value)
    return str(value)


def _threads(cfg: Any) -> int:
    """``threads``: ``auto`` (all cores) or a positive int; configs without it: ``auto``."""
    from smile_marl.cpus import available_cpus

    try:
        value = _get(cfg, "threads")
    except ValueError:
        value = "auto"
    if value == "auto":
        return available_cpus()
    if not isinstance(value, int) or isinstance(value, bool) or value < 1:
        _fail("threads", "'auto' or a positive int", value)
    return int(value)


def _loss(cfg: Any) -> str:
    """``algo.loss``; configs written before it existed trained with PPO."""
    try:
        _get(cfg, "algo.loss")
    except ValueError:
        return "ppo"
    loss = _get(cfg, "algo.loss")
    if not isinstance(loss, str) or not loss:
        _fail("algo.loss", "the name of a learning rule (smile_marl.algos.rules)", loss)
    return loss  # a registered rule: checked where the rule is looked up (get_rule)


def _plain(value: Any) -> Any:
    try:
        from omegaconf import OmegaConf

        if OmegaConf.is_config(value):
            return OmegaConf.to_container(value, resolve=True)
    except ImportError:  # pragma: no cover - hydra is part of the torchrl extra
        pass
    return value


def _on_policy(cfg: Any, total: int) -> dict[str, Any]:
    """The on-policy group's settings (collector, PPO, optimiser, model) and what derives from
    them: steps per batch, iterations, minibatches."""
    num_envs = _int(cfg, "algo.num_envs")
    frames = _int(cfg, "algo.frames_per_batch")
    if frames % num_envs:
        _fail("algo.frames_per_batch", f"a multiple of algo.num_envs={num_envs}", frames)
    minibatch = _int(cfg, "algo.minibatch_size")
    if minibatch > frames:
        _fail("algo.minibatch_size", f"<= algo.frames_per_batch={frames}", minibatch)
    if frames % minibatch:
        _fail("algo.minibatch_size", f"a divisor of algo.frames_per_batch={frames}", minibatch)
    if total < frames:
        _fail("total_frames", f">= algo.frames_per_batch={frames} (one iteration)", total)
    return {
        "num_envs": num_envs,
        "frames_per_batch": frames,
        "epochs": _int(cfg, "algo.epochs"),
        "minibatch_size": minibatch,
        "lr": _num(cfg, "algo.lr"),
        "anneal_lr": _bool(cfg, "algo.anneal_lr"),
        "max_grad_norm": _num(cfg, "algo.max_grad_norm"),
        "clip_epsilon": _num(cfg, "algo.clip_epsilon", high=1.0),
        "entropy_coeff": _num(cfg, "algo.entropy_coeff", open_low=False),
        "critic_coeff": _num(cfg, "algo.critic_coeff", open_low=False),
        "lmbda": _num(cfg, "algo.lmbda", high=1.0, open_low=False),
        "normalize_advantage": _bool(cfg, "algo.normalize_advantage"),
        "normalize_observations": _bool(cfg, "algo.normalize_observations"),
        "scale_rewards": _bool(cfg, "algo.scale_rewards"),
        # configs from before it was a setting trained with the default
        "predictor_lr": _num(cfg, "algo.predictor_lr") if _has(cfg, "algo.predictor_lr") else 1e-3,
        "hidden": _widths(cfg, "algo.model.hidden"),
        "activation": _choice(cfg, "algo.model.activation", ACTIVATIONS),
        "share_params": _bool(cfg, "algo.model.share_params"),
        "init_log_std": _num(cfg, "algo.model.init_log_std", low=-math.inf),
        "critic": _choice(cfg, "algo.model.critic", CRITICS),
        "steps_per_batch": frames // num_envs,
        "iterations": math.ceil(total / frames),
        "minibatches": frames // minibatch,
    }


def _has(cfg: Any, key: str) -> bool:
    try:
        _get(cfg, key)
    except ValueError:
        return False
    return True


def _partition(cfg: Any, view: str) -> Any:
    """``env.partition``: ``joints`` (also for configs from before it), a MaMuJoCo name, or a
    list of groups of joint names (checked by the env)."""
    try:
        value = _plain(_get(cfg, "env.partition"))
    except ValueError:
        return "joints"
    if value is None:
        return "joints"
    if view == "robot" and value != "joints":
        _fail("env.partition", "joints with env.view=robot (one agent for the whole robot)", value)
    return value


def _collector(cfg: Any, *, on_policy: bool, loss: str) -> CollectorSettings:
    """``collector``: where collection runs (configs from before it: ``local``)."""
    try:
        node = _get(cfg, "collector")
    except ValueError:
        return CollectorSettings()
    name = _choice(cfg, "collector.name", COLLECTORS)
    if name == "local":
        return CollectorSettings()
    if not on_policy:
        _fail("collector", f"local with algo.loss={loss} (it collects in its own loop; "
              "collector=ray goes with ppo, a2c and reinforce)", name)  # fmt: skip
    if importlib.util.find_spec("ray") is None:
        raise ValueError(
            "config collector: collector=ray needs Ray, which is not installed (pip install "
            "'smile-marl[train,ray]'); or use collector=local"
        )
    plugins = cfg.get("plugins") if hasattr(cfg, "get") else None
    files = [p for p in plugins or () if isinstance(p, str) and p.endswith(".py")]
    if files:
        raise ValueError(
            f"config plugins: {files} with collector=ray: Ray's workers import a plugin by its "
            "module name, never from a .py path; install it as a module (pip install -e your "
            "package) and name it (plugins=[my_package.my_plugin]), or use collector=local"
        )
    address = node.get("address") if hasattr(node, "get") else None
    if address is not None and (not isinstance(address, str) or not address):
        _fail("collector.address", "null (a local Ray) or an address (auto, host:6379)", address)
    return CollectorSettings(
        name=name,
        workers=_int(cfg, "collector.workers"),
        cpus_per_worker=_int(cfg, "collector.cpus_per_worker"),
        address=address,
    )


def derive(cfg: Any) -> RunSettings:
    """Validate the composed config (a DictConfig or nested dict) and derive dependent values:
    :class:`OnPolicySettings` where the rule's group is the on-policy one, else
    :class:`RunSettings` (the rule reads its own group, ``algo.<rule>.*``)."""
    import torch

    import smile_marl
    from smile_marl import coordination

    env_id = _choice(cfg, "env.id", smile_marl.registered_ids())
    method = _choice(cfg, "doi.method", sorted(coordination.METHODS))
    device = _choice(cfg, "device", DEVICES)
    if device == "auto":
        device = "cuda" if torch.cuda.is_available() else "cpu"
    elif device == "cuda" and not torch.cuda.is_available():
        _fail("device", "'auto' or 'cpu' (no CUDA device is available)", "cuda")
    logger = _plain(_get(cfg, "logger"))
    if not isinstance(logger, dict) or logger.get("backend") not in LOGGERS:
        got = logger.get("backend") if isinstance(logger, dict) else logger
        _fail("logger", f"one of {list(LOGGERS)}", got)
    logger = dict(logger)
    package = LOGGER_PACKAGES.get(logger["backend"])
    if package is not None and importlib.util.find_spec(package) is None:
        raise ValueError(
            f"config logger: backend {logger['backend']} needs the {package} package, which is "
            f"not installed (pip install {package}); or use logger=csv"
        )
    total = _int(cfg, "total_frames")
    if total > MAX_FRAMES:
        _fail("total_frames", f"<= {MAX_FRAMES:,} (the largest budget smile-train runs)", total)
    seed = _get(cfg, "seed")
    if not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed <= SEED_MAX:
        _fail("seed", f"an int in [0, {SEED_MAX}]", seed)

    view = _choice(cfg, "env.view", ("joints", "robot"))
    if view == "robot" and coordination.METHODS[method].graph_kind != "none":
        _fail(
            "doi",
            "none with env.view=robot (one agent for the whole robot: nothing to coordinate)",
            method,
        )
    loss = _loss(cfg)
    threads = _threads(cfg)
    on_policy = "frames_per_batch" in _get(cfg, "algo")
    env_kwargs = dict(_plain(_get(cfg, "env.kwargs")) or {})
    partition = _partition(cfg, view)
    if partition != "joints":  # the robot's argument (absent for "joints": as before it was)
        env_kwargs["partition"] = partition
    settings = (OnPolicySettings if on_policy else RunSettings)(
        env_name=str(_get(cfg, "env.name")),
        env_id=env_id,
        view=view,
        env_kwargs=env_kwargs,
        loss=loss,
        threads=threads,
        max_cycles=_int(cfg, "env.max_cycles"),
        gamma=_num(cfg, "env.gamma", high=1.0),
        method=method,
        doi_kwargs=dict(_plain(_get(cfg, "doi.kwargs")) or {}),
        total_frames=total,
        seed=int(seed),
        device=device,
        logger=logger,
        eval_episodes=_int(cfg, "algo.eval.episodes"),
        eval_every=_int(cfg, "algo.eval.every", minimum=0),
        checkpoint_every=_int(cfg, "algo.checkpoint_every"),
        resume=_bool(cfg, "resume", default=False),
        overwrite=_bool(cfg, "overwrite", default=False),
        progress=_bool(cfg, "progress", default=True),
        collector=_collector(cfg, on_policy=on_policy, loss=loss),
        **(_on_policy(cfg, total) if on_policy else {}),
    )
    if on_policy and settings.collector.workers > 1:
        workers = settings.collector.workers
        if settings.num_envs % workers:  # type: ignore[attr-defined]
            _fail("algo.num_envs", f"a multiple of collector.workers={workers}",
                  settings.num_envs)  # type: ignore[attr-defined]  # fmt: skip
    # The coordination config is validated by its own dataclass, early: a bad doi.kwargs fails
    # here, before any env is built.
    try:
        env = smile_marl.make(env_id, **settings.env_kwargs)
    except ValueError as err:  # a partition that names no joint of this robot, ...
        text = str(err)
        where = "env." if text.startswith("partition") else "env: "
        raise ValueError(f"config {where}{text}") from None
    n_agents = len(env.possible_agents)
    try:
        kwargs = coordination.env_kwargs(
            method,
            settings.doi_kwargs,
            n_agents=n_agents,
            action_dim=env.action_width if view == "joints" else n_agents,
            adjacency=env.agent_adjacency,
        )
        coordination.make(
            method,
            n_agents=n_agents,
            local_dim=env.layout.local_dim,
            global_dim=env.layout.global_dim,
            **kwargs,
        )
    except ValueError as err:
        raise ValueError(f"config doi.kwargs: {err}") from None
    return settings


def _leaves(d: Any, prefix: str = "") -> list[str]:
    out: list[str] = []
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and v and key not in FREE_KEYS:
            out += _leaves(v, f"{key}.")
        else:
            out.append(key)
    return out


def known_keys(loss: str | None = None) -> set[str]:
    """Every setting the config tree defines: config.yaml's top-level keys and the keys of every
    option of the ``env``, ``doi``, ``algo``, ``logger`` and ``collector`` groups; with
    ``loss``, the ``algo`` keys of the options that train that rule only (``algo=cem`` has no
    ``algo.lr``), where the tree has one (a plugin's rule brings its own group: then every
    option's). The tree (package data) is read once per rule name; the set is the caller's."""
    return set(_known_keys(loss))


@functools.cache
def _known_keys(loss: str | None) -> frozenset[str]:
    import yaml

    top = yaml.safe_load((CONFIG_DIR / "config.yaml").read_text())
    keys = {k for k in top if k not in ("defaults", "hydra")}
    algo: dict[str, tuple[set[str], list[str], Any]] = {}  # option: (keys, defaults, its loss)
    for group in ("env", "doi", "algo", "logger", "collector"):
        for path in sorted((CONFIG_DIR / group).glob("*.yaml")):
            text = path.read_text()
            data = yaml.safe_load(text) or {}
            defaults = data.pop("defaults", None) or []
            # a file in Hydra's _global_ package (doi/apodt.yaml) names its groups itself
            is_global = any(ln.split() == ["#", "@package", "_global_"] for ln in text.splitlines())
            found = set(_leaves(data, "" if is_global else f"{group}."))
            if group == "algo" and not is_global:
                parents = [d for d in defaults if isinstance(d, str) and d != "_self_"]
                algo[path.stem] = (found, parents, data.get("loss"))
            else:
                keys |= found

    def chain(option: str, seen: tuple[str, ...] = ()) -> tuple[set[str], Any]:
        own, parents, own_loss = algo.get(option, (set(), [], None))
        found, rule = set(own), own_loss
        for parent in parents:
            if parent not in seen:
                more, their_loss = chain(parent, (*seen, option))
                found |= more
                rule = rule if rule is not None else their_loss
        return found, rule

    resolved = {option: chain(option) for option in algo}
    mine = [found for found, rule in resolved.values() if rule == loss]
    for found in mine if loss is not None and mine else [f for f, _ in resolved.values()]:
        keys |= found
    return frozenset(keys)


def _initials(name: str) -> str:
    return "".join(part[0] for part in name.split("_") if part)


def check_known_keys(cfg: Any, *, free: tuple[str, ...] = ()) -> None:
    """A ValueError for the first setting no config group defines (``+algo.learning_rate=1``),
    with the close matches; the subtrees in :data:`FREE_KEYS` and ``free`` are checked by their
    owners."""
    plain = _plain(cfg)
    if not isinstance(plain, dict):
        return
    rule = plain.get("algo", {}).get("loss") if isinstance(plain.get("algo"), dict) else None
    known = known_keys(rule if isinstance(rule, str) else None)
    for key in _leaves(plain):
        if key in known or any(key.startswith(f"{sub}.") for sub in (*FREE_KEYS, *free)):
            continue
        section = key.rsplit(".", 1)[0] + "." if "." in key else ""
        siblings = sorted(
            k for k in known if k.startswith(section) and "." not in k[len(section) :]
        )
        last = key.rsplit(".", 1)[-1]
        # close matches among the same section's keys first (and abbreviations: lr for
        # learning_rate), then anywhere
        names = {k.rsplit(".", 1)[-1]: k for k in siblings}
        close = [names[n] for n in difflib.get_close_matches(last, list(names), n=3, cutoff=0.6)]
        close += [k for k in siblings if k.rsplit(".", 1)[-1] == _initials(last) and k not in close]
        if not close:
            close = difflib.get_close_matches(key, sorted(known), n=3, cutoff=0.75)
        hint = f"; did you mean {' or '.join(close)}?" if close else ""
        if not close and siblings:
            hint = f"; {section.rstrip('.') or 'the top level'} has {siblings}"
        if key in MOVED:  # smile_marl 0.1's place of a key
            hint = f"; since smile_marl 0.2 it is {MOVED[key]}"
        raise ValueError(f"config {key}: unknown setting{hint}")


# Readers for a learning rule's own config group (``algo.<rule>.<key>``), with the same checks
# and one-line messages as the trainer's settings.
get_setting = _get
get_int = _int
get_widths = _widths
