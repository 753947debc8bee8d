"""What the hostile-root tests share: a victim file outside the shared folder, and its digest."""

from __future__ import annotations

import hashlib
from pathlib import Path


def digest(path: Path) -> str:
    """The SHA-256 of ``path``'s bytes."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def plant_victim(tmp_path: Path) -> Path:
    """``<tmp_path>/home/authorized_keys``: a file a co-user would like to write."""
    victim = tmp_path / "home" / "authorized_keys"
    victim.parent.mkdir()
    victim.write_text("ssh-ed25519 AAAA the owner's key\n")
    return victim
