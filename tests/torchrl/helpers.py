"""Shared checks for the TorchRL env tests."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch


def assert_steps_match(
    fast: Any,
    ref: Any,
    *,
    group: str,
    generic_step: Callable[[Any, Any], Any],
    gate: str,
    steps: int = 40,
    scale: float = 1.0,
) -> int:
    """Step ``fast`` (its fused ``step_and_maybe_reset``) and ``ref`` (``generic_step(ref, td)``)
    side by side with the same random actions and a policy output riding along in the root, and
    require the same keys, dtypes and values, bit for bit, in both outputs of every step. The
    method named ``gate`` on ``fast`` (which decides the fused path) must say yes every time.
    Returns how many sub-env episodes ended, so that callers can require resets were compared."""
    spec = fast.full_action_spec[group, "action"]
    gen = torch.Generator().manual_seed(0)
    td_f, td_r = fast.reset(), ref.reset()
    used: list[bool] = []
    original = getattr(fast, gate)
    setattr(fast, gate, lambda td: used.append(original(td)) or used[-1])
    ended = 0
    for _ in range(steps):
        a = (torch.rand(spec.shape, generator=gen) * 4 - 2).clamp(spec.low, spec.high) * scale
        for td in (td_f, td_r):
            td.set((group, "action"), a.clone())
            td.set((group, "loc"), a.clone())  # a policy's outputs ride along to the next root
            td.set("collector_step", torch.ones(*td.batch_size, 1))
        out_f, td_f = fast.step_and_maybe_reset(td_f)
        out_r, td_r = generic_step(ref, td_r)
        for got, want in ((out_f, out_r), (td_f, td_r)):
            assert set(got.keys(True, True)) == set(want.keys(True, True))
            assert got.batch_size == want.batch_size and got.device == want.device
            for key in want.keys(True, True):
                assert got[key].dtype == want[key].dtype, key
                torch.testing.assert_close(got[key], want[key], rtol=0, atol=0, msg=str(key))
        ended += int(out_r["next", "done"].sum())
    assert all(used) and len(used) == steps
    return ended
