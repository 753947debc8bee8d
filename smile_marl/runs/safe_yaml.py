"""YAML from a folder someone else may write (a run dir's ``config.yaml``), parsed with limits.

``yaml.safe_load`` constructs no object a tag names, but it still expands anchors and aliases:
a 1.5 KB "billion laughs" document is a tree of 10⁹ nodes to anything that walks it. A run's
``config.yaml`` is written by smile_marl (OmegaConf's YAML: no anchors, no aliases, a few
levels deep), so :func:`load_plain_yaml` reads only that shape: it refuses aliases, more than
:data:`MAX_DEPTH` nested levels or :data:`MAX_NODES` scalars and collections, before anything is
constructed. The size is bounded by whoever read the text (:mod:`smile_marl.runs.safe_files`).
"""

from __future__ import annotations

from typing import Any

__all__ = ["MAX_DEPTH", "MAX_NODES", "load_plain_yaml"]

MAX_DEPTH = 32
MAX_NODES = 100_000


def load_plain_yaml(text: str, where: str) -> Any:
    """``text`` as plain data (``yaml.safe_load``), after checking its events: no alias, at most
    :data:`MAX_DEPTH` levels, at most :data:`MAX_NODES` nodes. A ValueError names ``where`` and
    the reason (``yaml.YAMLError`` for a syntax error or an unknown tag, as ``safe_load``
    raises)."""
    import yaml

    depth = nodes = 0
    for event in yaml.parse(text, Loader=yaml.SafeLoader):
        if isinstance(event, yaml.AliasEvent):
            raise ValueError(
                f"{where}: holds a YAML alias (*{event.anchor}); a run's config is plain YAML "
                "without anchors or aliases (not expanded)"
            )
        if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
            depth += 1
            if depth > MAX_DEPTH:
                raise ValueError(f"{where}: nested deeper than {MAX_DEPTH} levels (not read)")
        elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            depth -= 1
        if isinstance(event, yaml.NodeEvent):
            nodes += 1
            if nodes > MAX_NODES:
                raise ValueError(f"{where}: more than {MAX_NODES:,} YAML nodes (not read)")
    return yaml.safe_load(text)
