"""Coordination graphs: Degree-of-Interaction (DoI) methods as TensorDict modules (torch only).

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

Register your own with :func:`register` (see :mod:`smile_marl.coordination.base`).
"""

from __future__ import annotations

from smile_marl.coordination.apodt import APODT, APODTConfig
from smile_marl.coordination.attention import Attention, AttentionConfig
from smile_marl.coordination.base import (
    METHODS,
    CoordinationConfig,
    CoordinationModule,
    doi_diagnostics,
    env_kwargs,
    make,
    register,
)
from smile_marl.coordination.fixed import (
    Full,
    FullConfig,
    Independent,
    IndependentConfig,
    Physical,
    PhysicalConfig,
)
from smile_marl.coordination.nets import AgentLinear, AgentMLP
from smile_marl.coordination.podt import PODT, PODTConfig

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
    "doi_diagnostics",
    "env_kwargs",
    "make",
    "register",
]

for _name, _cls in (
    ("none", Independent),
    ("full", Full),
    ("physical", Physical),
    ("attention", Attention),
    ("podt", PODT),
    ("apodt", APODT),
):
    register(_name, _cls)
