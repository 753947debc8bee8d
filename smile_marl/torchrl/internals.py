"""Every TorchRL and tensordict internal that smile_marl relies on, in one place, with why.

``tests/torchrl/test_internals.py`` pins each one: it fails when a TorchRL or tensordict release
renames or removes it, before a run silently loses its exact resume or its fast path.

* ``Collector._carrier``: the TensorDict of the step in flight; a checkpoint saves it so that a
  resumed run collects the very next frames (:func:`collector_carrier`).
* ``TensorDict._tensordict``, ``._device``, ``._batch_size``, ``._get_str``, ``._set_str`` and
  ``TensorDict._new_unsafe``: the batched env's fused ``step_and_maybe_reset``
  (:mod:`smile_marl.torchrl.env`) reads and builds its TensorDicts without TorchRL's per-call
  key walks (the same TensorDicts, tested against the generic path).
* ``EnvBase._post_step_mdp_hooks``: the fused path runs only when no such hook is set.
* ``Transform._step``: :class:`~smile_marl.torchrl.normalization.NormalizedEnv` applies its
  ``RunningNorm`` to the fused path's output (the override point of a ``Transform``).
"""

from __future__ import annotations

from typing import Any

__all__ = ["collector_carrier"]


def collector_carrier(collector: Any) -> Any:
    """The TensorDict that a TorchRL ``Collector`` carries from one step to the next (the
    observations the next frame is collected from); saved and restored for exact resume."""
    carrier = getattr(collector, "_carrier", None)
    if carrier is None:
        raise RuntimeError(
            "this TorchRL Collector keeps no '_carrier' (the data of the step in flight); exact "
            "resume needs it: use the torchrl version pinned in setup.cfg"
        )
    return carrier
