"""The AEC form of a parallel env, via PettingZoo's own conversion."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from pettingzoo.utils.conversions import parallel_to_aec


def aec_constructor(parallel_cls: Callable[..., Any]) -> Callable[..., Any]:
    """``env(**kwargs)``: ``parallel_to_aec(parallel_cls(**kwargs))`` (OrderEnforcing-wrapped)."""

    def env(**kwargs: Any) -> Any:
        return parallel_to_aec(parallel_cls(**kwargs))

    env.__doc__ = f"The AEC form of :class:`{parallel_cls.__name__}` (same keyword arguments)."
    return env
