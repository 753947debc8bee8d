"""The coordination methods' config dataclasses: what ``doi.kwargs`` may set, torch-free.

Each shipped method's configuration is a keyword-only dataclass that checks its values in
``__post_init__`` (a ValueError naming the field); the modules (:mod:`.fixed`,
:mod:`.attention`, :mod:`.podt`, :mod:`.apodt`) take them. They live here, apart from the
modules, so that ``smile-train`` checks a ``doi.kwargs`` typo without importing torch
(:func:`smile_marl.coordination.config_class`). :data:`SHIPPED` names each shipped method's
config; a method of yours declares its own as its module's ``config_cls``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

__all__ = [
    "SHIPPED",
    "APODTConfig",
    "AttentionConfig",
    "CoordinationConfig",
    "FullConfig",
    "IndependentConfig",
    "PODTConfig",
    "PhysicalConfig",
    "check_int",
    "check_positive",
]


@dataclass(kw_only=True)
class CoordinationConfig:
    """Configuration shared by every method (keyword-only).

    Attributes:
        n_agents: ``n``, the number of agents (joints).
        local_dim: ``L``, the width of each agent's local state ``s_i``.
        global_dim: ``G``, the width of the global state ``s_g``.
        group: the TensorDict group key (``"joint"`` for the joint-agent envs).
    """

    n_agents: int
    local_dim: int
    global_dim: int
    group: str = "joint"

    def __post_init__(self) -> None:
        for name in ("n_agents", "local_dim"):
            check_int(name, getattr(self, name), minimum=1)
        check_int("global_dim", self.global_dim, minimum=0)
        if not isinstance(self.group, str) or not self.group:
            raise ValueError(f"group must be a non-empty string, got {self.group!r}")


def check_int(name: str, value: Any, *, minimum: int, maximum: int | None = None) -> None:
    ok = isinstance(value, int) and not isinstance(value, bool) and value >= minimum
    if ok and maximum is not None:
        ok = value <= maximum
    if not ok:
        span = f">= {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"
        raise ValueError(f"{name} must be an int {span}, got {value!r}")


def check_positive(name: str, value: Any) -> None:
    if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be a positive number, got {value!r}")


@dataclass(kw_only=True)
class IndependentConfig(CoordinationConfig):
    """``none``: no coordination (the IPPO baseline)."""


@dataclass(kw_only=True)
class FullConfig(CoordinationConfig):
    """``full``: every agent sees every agent's state with weight 1 (the centralised input)."""


@dataclass(kw_only=True)
class PhysicalConfig(CoordinationConfig):
    """``physical``: fixed weights from the robot's kinematic adjacency.

    Attributes:
        adjacency: ``[n, n]`` 0/1 (or non-negative) matrix, e.g. the env's
            ``decomposition.adjacency``; required.
        self_weight: weight of an agent's own state (the diagonal).
        hops: link agents up to this many joints apart (1: direct neighbours).
        normalize: divide each row by its sum (rows then sum to 1).
    """

    adjacency: Any = None
    self_weight: float = 1.0
    hops: int = 1
    normalize: bool = False

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.adjacency is None:
            raise ValueError("physical coordination needs adjacency=[n, n] (the kinematic graph)")
        adj = self.adjacency
        if hasattr(adj, "detach"):  # a torch tensor (this module imports no torch)
            adj = adj.detach().cpu()
        adj = np.asarray(adj, dtype=np.float64)
        n = self.n_agents
        if adj.shape != (n, n):
            raise ValueError(f"adjacency must have shape ({n}, {n}), got {adj.shape}")
        if not np.isfinite(adj).all() or (adj < 0).any():
            raise ValueError("adjacency must be finite and non-negative")
        if not isinstance(self.hops, int) or self.hops < 1:
            raise ValueError(f"hops must be an int >= 1, got {self.hops!r}")
        if self.self_weight < 0:
            raise ValueError(f"self_weight must be >= 0, got {self.self_weight!r}")


@dataclass(kw_only=True)
class AttentionConfig(CoordinationConfig):
    """ATTENTION's configuration.

    Attributes:
        feature_dim: ``b``, the width of ``f_i = F_in(s_i)``.
        key_dim: ``h``, the width of ``K_ij``.
        value_dim: ``m``, the width of ``V_ij``.
        hidden: hidden widths of ``F_in`` and of the attention and value MLPs.
        share_params: one set of parameters for all agents (else one per agent).
        agent_id: append a one-hot agent id to ``s_i`` (default: when ``share_params``).
        temperature: logits are ``K_iiᵀ K_ij / temperature`` (1: the paper's eq. 2).
        local_skip: also give each agent its own raw local state, ``ŝ_i = s_i ⊕ concat_j
            Att(i, j)·V_ij ⊕ s_g`` (``L`` more numbers). Not in eq. 3, where ``s_i`` reaches
            agent ``i`` only through ``V_ii``; off by default.
    """

    feature_dim: int = 32
    key_dim: int = 16
    value_dim: int = 8
    hidden: Sequence[int] = (64,)
    share_params: bool = False
    agent_id: bool | None = None
    temperature: float = 1.0
    local_skip: bool = False

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("feature_dim", "key_dim", "value_dim"):
            check_int(name, getattr(self, name), minimum=1)
        self.hidden = tuple(self.hidden)
        for h in self.hidden:
            check_int("hidden width", h, minimum=1)
        check_positive("temperature", self.temperature)
        if not isinstance(self.local_skip, bool):
            raise ValueError(f"local_skip must be a bool, got {self.local_skip!r}")
        if self.agent_id is None:
            self.agent_id = bool(self.share_params)


@dataclass(kw_only=True)
class PODTConfig(CoordinationConfig):
    """PODT's configuration.

    Attributes:
        top_k: links per agent besides itself, in ``[0, n_agents - 1]``.
        action_dim: ``A``, each agent's action width (1 for one joint).
        hidden: hidden widths of each predictor.
        share_params: one predictor for all agents (with a one-hot agent id input).
        ema: weight of a new batch in the running DoI estimate, in ``(0, 1]``.
        weighting: ``"binary"`` (w = 1 on links) or ``"doi"`` (w = e_ij / max_l e_il).
        layout: ``"dense"`` (eq. 1, all ``n`` blocks) or ``"compact"`` (linked blocks only).
    """

    top_k: int = 2
    action_dim: int = 1
    hidden: Sequence[int] = (64,)
    share_params: bool = False
    ema: float = 0.1
    weighting: str = "binary"
    layout: str = "dense"

    def __post_init__(self) -> None:
        super().__post_init__()
        check_int("top_k", self.top_k, minimum=0, maximum=self.n_agents - 1)
        check_int("action_dim", self.action_dim, minimum=1)
        self.hidden = tuple(self.hidden)
        for h in self.hidden:
            check_int("hidden width", h, minimum=1)
        check_positive("ema", self.ema)
        if self.ema > 1:
            raise ValueError(f"ema must be in (0, 1], got {self.ema!r}")
        if self.weighting not in ("binary", "doi"):
            raise ValueError(f"weighting must be 'binary' or 'doi', got {self.weighting!r}")
        if self.layout not in ("dense", "compact"):
            raise ValueError(f"layout must be 'dense' or 'compact', got {self.layout!r}")


@dataclass(kw_only=True)
class APODTConfig(AttentionConfig):
    """A-PODT's configuration: ATTENTION's fields, PODT's graph fields, and ``tau``.

    Attributes:
        tau: τ in eq. 5, in ``[0, 1]`` (0: plain attention; 1: attention learns only to match
            the PODT graph).
        support: ``"dense"`` (attention over all ``n`` agents, eq. 2 as written) or ``"podt"``
            (each agent attends only to itself and its current PODT links: ``n·(top_k + 1)``
            pairs instead of ``n²``, O(n·k); ``Att`` is zero off the PODT graph).
        target: ``"running"`` (PODT's running graph) or ``"transition"`` (each sample's PODT
            prediction errors); see the module docstring.
        scale: ``"raw"`` (eq. 5 as written) or ``"matched"``: the alignment gradient is
            rescaled to the policy gradient's norm over the attention parameters before the
            mix, so that τ is the alignment's share of the step. Under Adam a constant factor on
            the whole gradient changes nothing, and the raw alignment gradient is 1–20% of the
            policy's (``benchmarks/apodt_gradient_scale.py``): raw eq. 5 is then nearly
            ATTENTION's update whatever τ is. ``"matched"`` needs the two gradients apart (two
            attention passes, :meth:`APODT.mix_gradients`).
        top_k, action_dim, predictor_hidden, ema, weighting: the PODT graph (see
            :class:`~smile_marl.coordination.podt.PODTConfig`).
    """

    tau: float = 0.5
    support: str = "dense"
    target: str = "running"
    scale: str = "raw"
    top_k: int = 2
    action_dim: int = 1
    predictor_hidden: Sequence[int] = (64,)
    ema: float = 0.1
    weighting: str = "binary"

    def __post_init__(self) -> None:
        super().__post_init__()
        if not isinstance(self.tau, (int, float)) or not 0.0 <= self.tau <= 1.0:
            raise ValueError(f"tau must be a number in [0, 1], got {self.tau!r}")
        self.predictor_hidden = tuple(self.predictor_hidden)
        if self.support not in ("dense", "podt"):
            raise ValueError(f"support must be 'dense' or 'podt', got {self.support!r}")
        if self.target not in ("running", "transition"):
            raise ValueError(f"target must be 'running' or 'transition', got {self.target!r}")
        if self.scale not in ("raw", "matched"):
            raise ValueError(f"scale must be 'raw' or 'matched', got {self.scale!r}")
        self.podt_config()  # validates top_k, ema, weighting

    def attention_config(self) -> AttentionConfig:
        """ATTENTION's part (every one of its fields is one of this config's)."""
        return AttentionConfig(**{f.name: getattr(self, f.name) for f in fields(AttentionConfig)})

    def podt_config(self) -> PODTConfig:
        return PODTConfig(
            n_agents=self.n_agents,
            local_dim=self.local_dim,
            global_dim=self.global_dim,
            group=self.group,
            top_k=self.top_k,
            action_dim=self.action_dim,
            hidden=self.predictor_hidden,
            share_params=self.share_params,
            ema=self.ema,
            weighting=self.weighting,
        )


#: each shipped method's config dataclass (the modules' ``config_cls``; a test holds them equal)
SHIPPED: dict[str, type[CoordinationConfig]] = {
    "none": IndependentConfig,
    "full": FullConfig,
    "physical": PhysicalConfig,
    "attention": AttentionConfig,
    "podt": PODTConfig,
    "apodt": APODTConfig,
}
