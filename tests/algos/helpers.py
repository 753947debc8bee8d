"""What several trainer tests assert the same way."""

from __future__ import annotations

from smile_marl.algos.lease import LEASE_LOST_EXIT


def lease_lost_line(returncode: int, err: str) -> str:
    """The one line of a trainer that lost its lease (exit LEASE_LOST_EXIT, no traceback)."""
    assert returncode == LEASE_LOST_EXIT, err[-2000:]
    lines = [ln for ln in err.splitlines() if ln.startswith("smile-train:")]
    assert len(lines) == 1 and "Traceback" not in err, err[-2000:]
    return lines[0]
