"""The coordination-module contract, its config dataclass, the registry and DoI diagnostics.

A coordination module is a ``tensordict.nn`` module:

* reads ``(group, "observation")``: ``[*B, n, L + G]``, each agent's ``s_i ⊕ s_g`` as laid out by
  the joint-agent envs (``s_i`` first, ``L`` wide; ``s_g`` last, ``G`` wide);
* writes ``(group, "enhanced_observation")``: ``[*B, n, M]``, the enhanced state ``ŝ_i``;
* writes ``(group, "doi")``: ``[*B, n, n]``, row ``i`` the weights agent ``i`` gives every agent.

``group`` is ``"joint"`` by default (TorchRL's name for agents ``joint_0 … joint_{n-1}``). Any
number of batch dims ``*B``. Methods subclass :class:`CoordinationModule`, implement
:meth:`~CoordinationModule.coordinate` on plain tensors, and register with :func:`register`.

Adding your own method::

    from dataclasses import dataclass
    import torch
    from smile_marl import coordination

    @dataclass(kw_only=True)
    class MeanFieldConfig(coordination.CoordinationConfig):
        pass

    class MeanField(coordination.CoordinationModule):
        config_cls = MeanFieldConfig

        @property
        def enhanced_dim(self):
            return 2 * self.local_dim + self.global_dim

        def coordinate(self, obs):
            s, g = self.split(obs)
            mean = s.mean(dim=-2, keepdim=True).expand_as(s)
            doi = torch.full((*obs.shape[:-1], self.n_agents), 1 / self.n_agents)
            return torch.cat([s, mean, g], dim=-1), doi

    coordination.register("mean_field", MeanField)
    module = coordination.make("mean_field", n_agents=6, local_dim=2, global_dim=5)
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Iterator
from typing import Any, ClassVar

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from smile_marl.coordination.configs import CoordinationConfig
from smile_marl.runs.metrics import check_metric_names

__all__ = [
    "METHODS",
    "CoordinationConfig",
    "CoordinationModule",
    "doi_diagnostics",
    "env_kwargs",
    "make",
    "register",
]


class CoordinationModule(TensorDictModuleBase):
    """Base class: validates the observation, calls :meth:`coordinate`, writes the outputs.

    Subclasses set ``config_cls`` and implement :attr:`enhanced_dim` and :meth:`coordinate`.

    **Training hooks** (no-op defaults; the trainer calls them for every method and never names
    one). Per run: :meth:`from_env` completes the method's config from the robot (adjacency,
    action size, derived values); :meth:`predictor_parameters` are trained by
    :meth:`predictor_loss`, one epoch per batch, before the policy update. Per minibatch of the
    policy update: the loss runs inside :meth:`minibatch_pass`; :meth:`auxiliary_loss` is added
    to the policy loss before the backward pass; :meth:`after_backward` runs between the backward
    pass and the optimiser step (A-PODT's eq. 5) and may return a statistic
    (``doi/alignment_loss``). Per batch, after the update: :meth:`after_update` (PODT's running
    DoI); :meth:`metric_values` gives the values of its own :attr:`metrics`. :attr:`graph_kind`
    tells ``smile-explain`` what kind of graph it draws.
    """

    config_cls: ClassVar[type[CoordinationConfig]] = CoordinationConfig
    #: ``"learned"`` (a function of the state), ``"static"`` (learned, the same for every
    #: state), ``"running"`` (a running estimate, fixed during a rollout), ``"fixed"`` (set by the
    #: robot or the method) or ``"none"`` (no coordination: each agent sees itself; the only
    #: method a whole-robot, single-agent run takes)
    graph_kind: ClassVar[str] = "learned"
    #: the method's own metrics, ``doi/<its registered name>/<metric>``, logged from
    #: :meth:`metric_values` as columns of ``metrics.csv``
    metrics: ClassVar[tuple[str, ...]] = ()

    def __init__(self, config: CoordinationConfig) -> None:
        super().__init__()
        if not isinstance(config, self.config_cls):
            raise ValueError(
                f"{type(self).__name__} needs a {self.config_cls.__name__}, "
                f"got {type(config).__name__}"
            )
        self.config = config
        self.n_agents = config.n_agents
        self.local_dim = config.local_dim
        self.global_dim = config.global_dim
        g = config.group
        self.in_keys = [(g, "observation")]
        self.out_keys = [(g, "enhanced_observation"), (g, "doi")]

    # -- the contract ------------------------------------------------------------------------
    @property
    def obs_dim(self) -> int:
        return self.local_dim + self.global_dim

    @property
    def enhanced_dim(self) -> int:
        """``M``, the width of each agent's enhanced observation."""
        raise NotImplementedError

    def coordinate(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``[*B, n, L + G]`` observations → (``[*B, n, M]`` enhanced, ``[*B, n, n]`` DoI)."""
        raise NotImplementedError

    # -- shared machinery --------------------------------------------------------------------
    def check_observation(self, obs: torch.Tensor) -> None:
        key = self.in_keys[0]
        if obs.dim() < 2:
            raise ValueError(
                f"{key} must be [*B, n_agents={self.n_agents}, {self.obs_dim}], "
                f"got shape {tuple(obs.shape)}"
            )
        if obs.shape[-2] != self.n_agents:
            raise ValueError(
                f"{key}: expected n_agents={self.n_agents} at dim -2, got {obs.shape[-2]} "
                f"(shape {tuple(obs.shape)})"
            )
        if obs.shape[-1] != self.obs_dim:
            raise ValueError(
                f"{key}: expected feature width local_dim + global_dim = {self.local_dim} + "
                f"{self.global_dim} = {self.obs_dim} at dim -1, got {obs.shape[-1]}"
            )

    def split(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``[*B, n, L + G]`` → (``s``: ``[*B, n, L]``, ``s_g``: ``[*B, n, G]``)."""
        return obs[..., : self.local_dim], obs[..., self.local_dim :]

    def weighted_states(self, s: torch.Tensor, g: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
        """Eq. 1: ``ŝ_i = concat(w_i1·s_1, …, w_in·s_n, s_g)``, ``w`` ``[*B, n, n]`` or ``[n, n]``.

        Returns ``[*B, n, n·L + G]``.
        """
        weighted = w[..., :, :, None] * s[..., None, :, :]  # [*B, n(i), n(j), L]
        weighted = weighted.flatten(-2)
        if weighted.shape[:-1] != g.shape[:-1]:
            weighted = weighted.expand(*g.shape[:-1], weighted.shape[-1])
        return torch.cat([weighted, g], dim=-1)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        obs = tensordict.get(self.in_keys[0])
        self.check_observation(obs)
        cache = self.__dict__.get("_shared_cache")
        key = (id(obs), obs._version)
        if cache is not None and cache.get("key") == key and cache["obs"] is obs:
            enhanced, doi = cache["out"]
        else:
            enhanced, doi = self.coordinate(obs)
            if cache is not None:
                cache.update(key=key, obs=obs, out=(enhanced, doi))
        tensordict.set(self.out_keys[0], enhanced)
        tensordict.set(self.out_keys[1], doi)
        return tensordict

    @contextlib.contextmanager
    def shared_forward(self) -> Iterator[None]:
        """Within the block, calls on the very same observation tensor reuse the first call's
        output (and its autograd graph): the actor and the critic of one loss evaluation, which
        share this module, then run it once. Gradients are unchanged; the second forward pass and
        its backward pass are saved."""
        self.__dict__["_shared_cache"] = {}
        try:
            yield
        finally:
            self.__dict__["_shared_cache"] = None

    def attention_parameters(self) -> list[torch.nn.Parameter]:
        """Parameters that A-PODT's gradient mixing treats as attention parameters (θ)."""
        return []

    def predictor_parameters(self) -> list[torch.nn.Parameter]:
        """Parameters trained by the method's own supervised loss (``predictor_loss``), not
        by the policy gradient; empty for methods without one."""
        return []

    # -- training hooks (no-op defaults) -------------------------------------------------------
    @classmethod
    def from_env(
        cls, kwargs: dict[str, Any], *, n_agents: int, action_dim: int, adjacency: Any
    ) -> dict[str, Any]:
        """The method's config kwargs completed from the robot: ``n_agents``, each agent's
        ``action_dim`` and the kinematic ``adjacency`` ``[n, n]`` are there to take. Returns a new
        dict; the default takes nothing."""
        return dict(kwargs)

    def predictor_loss(self, td: TensorDictBase) -> torch.Tensor:
        """The supervised loss of :meth:`predictor_parameters` on a minibatch of transitions
        (called only for a method that has such parameters)."""
        raise NotImplementedError(f"{type(self).__name__} has predictor parameters but no loss")

    def minibatch_pass(self) -> contextlib.AbstractContextManager[Any]:
        """The context the policy loss of one minibatch runs in: :meth:`shared_forward`."""
        return self.shared_forward()

    def auxiliary_loss(self, td: TensorDictBase) -> torch.Tensor | None:
        """A term added to the policy loss of the minibatch ``td`` before its backward pass
        (called after :meth:`minibatch_pass`'s block); None adds nothing."""
        return None

    def after_backward(self, td: TensorDictBase) -> float | None:
        """Called between the backward pass and the optimiser step, with the gradients in
        place (eq. 5 mixes them here); a float is logged as ``doi/alignment_loss``."""
        return None

    def after_update(self, td: TensorDictBase) -> None:
        """Called with the whole batch once the policy update of an iteration is done."""

    def metric_values(self) -> dict[str, float]:
        """The method's own metrics for this iteration's ``metrics.csv`` row (after
        :meth:`after_update`): values of the names it declares in :attr:`metrics`."""
        return {}

    def extra_repr(self) -> str:
        fields = ", ".join(
            f"{f.name}={getattr(self.config, f.name)!r}"
            for f in dataclasses.fields(self.config)
            if f.name != "adjacency"
        )
        return fields


METHODS: dict[str, type[CoordinationModule]] = {}
GRAPH_KINDS = ("learned", "static", "running", "fixed", "none")


def register(name: str, module_cls: type[CoordinationModule], *, overwrite: bool = False) -> None:
    """Register a coordination method as ``name``; its config is ``module_cls.config_cls``, the
    schema ``doi.kwargs`` is checked against (the fields the robot does not give), and
    ``doi=schema/<name>`` selects it in ``smile-train`` with that dataclass's defaults."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"method name must be a non-empty string, got {name!r}")
    if not (isinstance(module_cls, type) and issubclass(module_cls, CoordinationModule)):
        raise ValueError(f"{module_cls!r} is not a CoordinationModule subclass")
    if name in METHODS and not overwrite and METHODS[name] is not module_cls:
        raise ValueError(f"method {name!r} is already registered; pass overwrite=True to replace")
    if module_cls.graph_kind not in GRAPH_KINDS:
        raise ValueError(
            f"method {name!r}: graph_kind must be one of {list(GRAPH_KINDS)}, got "
            f"{module_cls.graph_kind!r}"
        )
    check_metric_names(module_cls.metrics, namespace=f"doi/{name}/", who=f"method {name!r}")
    METHODS[name] = module_cls
    _store_group(name)


def _store_group(name: str) -> None:
    """``doi=schema/<name>`` for ``smile-train``: the method with its config dataclass's
    defaults (a DoI method of yours needs no config file), stored with Hydra's ConfigStore
    where Hydra is installed (the train extra)."""
    try:
        from hydra.core.config_store import ConfigStore
    except ImportError:  # pragma: no cover - the torch extra without the train extra
        return
    ConfigStore.instance().store(group="doi/schema", name=name, node={"method": name, "kwargs": {}})


def make(
    method: str, *, n_agents: int, local_dim: int, global_dim: int, **config: Any
) -> CoordinationModule:
    """Build the registered coordination ``method`` with its config.

    Raises:
        ValueError: unknown method (the message lists the registered ones), an unknown config
            field (the message lists the method's fields), or an invalid value.
    """
    if method not in METHODS:
        raise ValueError(f"unknown coordination method {method!r}; registered: {sorted(METHODS)}")
    module_cls = METHODS[method]
    cfg_cls = module_cls.config_cls
    names = {f.name for f in dataclasses.fields(cfg_cls)}
    unknown = sorted(set(config) - names)
    if unknown:
        raise ValueError(
            f"unknown config field(s) {unknown} for method {method!r}; fields: {sorted(names)}"
        )
    cfg = cfg_cls(n_agents=n_agents, local_dim=local_dim, global_dim=global_dim, **config)
    return module_cls(cfg)


def env_kwargs(
    method: str, kwargs: dict[str, Any], *, n_agents: int, action_dim: int, adjacency: Any
) -> dict[str, Any]:
    """``kwargs`` for :func:`make` of ``method``, completed from the robot by the method's
    :meth:`~CoordinationModule.from_env` (ValueError for an unknown method)."""
    if method not in METHODS:
        raise ValueError(f"unknown coordination method {method!r}; registered: {sorted(METHODS)}")
    return METHODS[method].from_env(
        kwargs, n_agents=n_agents, action_dim=action_dim, adjacency=adjacency
    )


def doi_diagnostics(doi: torch.Tensor, *, link_threshold: float | None = None) -> dict[str, float]:
    """Summary statistics of a DoI batch ``[*B, n, n]`` for logging (``doi/*`` metrics).

    * ``row_entropy``: mean entropy (nats) of each row normalised to sum to 1;
    * ``off_diagonal_mass``: mean share of each row's weight given to other agents;
    * ``links``: mean number of other agents per row whose normalised weight exceeds
      ``link_threshold`` (default ``1 / n``, i.e. above uniform attention; a 0/1 graph counts its
      links exactly).
    """
    with torch.no_grad():
        doi = doi.detach().abs().float()
        n = doi.shape[-1]
        rows = doi / doi.sum(-1, keepdim=True).clamp_min(1e-12)
        entropy = -(rows * rows.clamp_min(1e-12).log()).sum(-1)
        eye = torch.eye(n, dtype=torch.bool, device=doi.device)
        off = rows.masked_fill(eye, 0.0)
        threshold = (1.0 / n) if link_threshold is None else link_threshold
        binary = bool(((doi == 0) | (doi == 1)).all())
        links = (off > 0).sum(-1) if binary else (off > threshold).sum(-1)
        return {
            "row_entropy": float(entropy.mean()),
            "off_diagonal_mass": float(off.sum(-1).mean()),
            "links": float(links.float().mean()),
        }
