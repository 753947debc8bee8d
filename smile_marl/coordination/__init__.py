"""Coordination graphs: Degree-of-Interaction (DoI) methods as TensorDict modules (torch).

``make(method, *, n_agents, local_dim, global_dim, **config)`` builds a registered method; every
module reads ``("joint", "observation") [*B, n, L + G]`` and writes
``("joint", "enhanced_observation") [*B, n, M]`` and ``("joint", "doi") [*B, n, n]``.

=============  ===========================================  ======================================
method         class / config                               what it is
=============  ===========================================  ======================================
``none``       :class:`Independent` / IndependentConfig     ``ŝ_i = s_i ⊕ s_g`` (IPPO)
``full``       :class:`Full` / FullConfig                   everyone sees everyone (centralised)
``physical``   :class:`Physical` / PhysicalConfig           fixed kinematic adjacency
``attention``  :class:`Attention` / AttentionConfig         eq. 2–3, dense, O(n²)
``podt``       :class:`PODT` / PODTConfig                   prediction-error graph, top-k, sparse
``apodt``      :class:`APODT` / APODTConfig                 attention pulled to PODT, eq. 4–5
=============  ===========================================  ======================================

Register your own with :func:`register` (see :mod:`smile_marl.coordination.base`); the
registry is :data:`METHODS`.

Importing the package costs nothing: the modules (and torch) load on the first use of a name
below, and the shipped methods are registered then. The config dataclasses
(:mod:`.configs`) and :func:`config_class` need no torch, so that ``smile-train`` answers a
``doi.kwargs`` typo in a second.
"""

from __future__ import annotations

import importlib
import sys
from typing import Any

from smile_marl.coordination.configs import SHIPPED as _SHIPPED_CONFIGS
from smile_marl.coordination.configs import (
    APODTConfig,
    AttentionConfig,
    CoordinationConfig,
    FullConfig,
    IndependentConfig,
    PhysicalConfig,
    PODTConfig,
)

__all__ = [
    "APODT",
    "METHODS",
    "PODT",
    "APODTConfig",
    "AgentLinear",
    "AgentMLP",
    "Attention",
    "AttentionConfig",
    "CoordinationConfig",
    "CoordinationModule",
    "Full",
    "FullConfig",
    "Independent",
    "IndependentConfig",
    "PODTConfig",
    "Physical",
    "PhysicalConfig",
    "config_class",
    "doi_diagnostics",
    "env_kwargs",
    "make",
    "method_names",
    "register",
]

_MODULES = {  # each name's module, loaded on first use (PEP 562)
    "METHODS": "base",
    "CoordinationModule": "base",
    "doi_diagnostics": "base",
    "env_kwargs": "base",
    "make": "base",
    "register": "base",
    "Independent": "fixed",
    "Full": "fixed",
    "Physical": "fixed",
    "Attention": "attention",
    "PODT": "podt",
    "APODT": "apodt",
    "AgentLinear": "nets",
    "AgentMLP": "nets",
}


def _load() -> None:
    """Import every module, bind its names here, and register the shipped methods (once)."""
    if "METHODS" in globals():
        return
    names = {n: getattr(importlib.import_module(f"{__name__}.{m}"), n) for n, m in _MODULES.items()}
    for method, config_cls in _SHIPPED_CONFIGS.items():  # FooConfig configures Foo
        if method not in names["METHODS"]:  # (one of yours registered through .base first)
            names["register"](method, names[config_cls.__name__.removesuffix("Config")])
    globals().update(names)


def __getattr__(name: str) -> Any:
    if name in _MODULES:
        _load()
        return globals()[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


def _registry_loaded() -> bool:
    # A method of yours registers through the registry's module, which then is loaded (with
    # torch); until then the registry holds the shipped methods only.
    return f"{__name__}.base" in sys.modules


def _configs() -> dict[str, type[CoordinationConfig]]:
    """Every registered method's config dataclass, by name: the shipped ones' (torch-free) while
    the registry is not loaded, which then holds those only."""
    if not _registry_loaded():
        return _SHIPPED_CONFIGS
    _load()
    return {name: cls.config_cls for name, cls in globals()["METHODS"].items()}


def config_class(method: str) -> type[CoordinationConfig] | None:
    """The config dataclass of the registered ``method``, or None for no such method; torch-free
    while the registry is not loaded."""
    return _configs().get(method)


def method_names() -> list[str]:
    """The registered methods' names, sorted (torch-free while the registry is not loaded)."""
    return sorted(_configs())
