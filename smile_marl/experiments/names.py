"""What may name a robot, a method or a run in a grid: safe as part of a run dir's name."""

from __future__ import annotations

import re
from typing import Any

__all__ = ["check_name"]

_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")


def check_name(name: Any, what: str) -> str:
    """``name`` if it is safe as part of a run dir's name, else a ValueError naming ``what``."""
    text = str(name)
    if not _NAME.fullmatch(text) or "__" in text or ".." in text:
        raise ValueError(
            f"{what} {text!r}: expected letters, digits, '_', '.' and '-' (no path separator, "
            "no '..', no '__')"
        )
    return text
