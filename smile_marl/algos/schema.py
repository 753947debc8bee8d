"""Settings schemas: a config group declared as a dataclass, validated in one line per mistake.

A schema is a dataclass whose fields are the group's settings; each field's default is the
setting's default and :func:`setting` adds its bounds, allowed values and a line of doc. The
same dataclass is registered with Hydra's ConfigStore (:func:`store`), so a config group starts
from it (``defaults: [schema/<name>@_here_, _self_]``, as BenchMARL's ``AlgorithmConfig``) and
composes with its defaults and types, and :func:`validate` checks a composed group (or a run
dir's saved one) against it::

    @dataclass(frozen=True, kw_only=True)
    class RandomSearchSettings:
        directions: int = setting(8, low=1, doc="perturbations per iteration")
        step_size: float = setting(0.02, low=0.0, open_low=True, doc="α")

    validate(RandomSearchSettings, {"directions": 4, "step_sise": 0.5}, "algo.random_search")
    # ValueError: config algo.random_search.step_sise: unknown setting; did you mean
    # algo.random_search.step_size?

Every error is a ``ValueError`` naming the full key (``config algo.lr: expected …``) and what was
expected. Field types: ``int`` (never a bool), ``float`` (an int is taken), ``bool`` (``true`` or
``false`` only), ``str``, ``list[int]`` (positive widths), ``Optional[...]``, ``Any`` (checked by
the field's ``check``), and nested schemas (a sub-group).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import typing
from collections.abc import Callable, Mapping
from typing import Any, TypeVar

__all__ = ["MISSING", "fields_of", "setting", "store", "suggest", "to_plain", "validate"]

T = TypeVar("T")
MISSING = dataclasses.MISSING
_TRUTHY = {"yes", "y", "on", "1", "true", "t"}
_FALSY = {"no", "n", "off", "0", "false", "f"}


def setting(
    default: Any = MISSING,
    *,
    doc: str = "",
    low: float | None = None,
    high: float | None = None,
    open_low: bool = False,
    open_high: bool = False,
    choices: tuple[Any, ...] | None = None,
    check: Callable[[Any], str | None] | None = None,
) -> Any:
    """A schema field: its default (a list is copied per instance), bounds (``low``/``high``,
    open or closed), allowed values, and ``check(value) -> why it is wrong or None`` for what
    the type cannot say."""
    meta = {"doc": doc, "low": low, "high": high, "open_low": open_low, "open_high": open_high,
            "choices": choices, "check": check}  # fmt: skip
    if isinstance(default, (list, dict)):
        value = default
        return dataclasses.field(default_factory=lambda: type(value)(value), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def fields_of(schema: type) -> dict[str, tuple[dataclasses.Field, Any]]:
    """``{name: (field, resolved type)}`` of a schema, in declaration order."""
    hints = typing.get_type_hints(schema)
    return {f.name: (f, hints[f.name]) for f in dataclasses.fields(schema) if f.init}


def _initials(name: str) -> str:
    return "".join(part[0] for part in name.split("_") if part)


def suggest(name: str, known: list[str]) -> list[str]:
    """The names of ``known`` that ``name`` is likely a typo of: close spellings, then a name
    that abbreviates it or that it abbreviates (``lr`` for ``learning_rate`` and back)."""
    close = difflib.get_close_matches(name, known, n=3, cutoff=0.6)
    short = [k for k in known if name in (_initials(k), k) or k == _initials(name)]
    return close + [k for k in short if k not in close]


def _full(where: str, name: str) -> str:
    return f"{where}.{name}" if where else name


def _unknown(where: str, key: str, known: list[str], moved: Mapping[str, str]) -> ValueError:
    if _full(where, key) in moved:  # a key that moved: its place now, not a look-alike
        hint = f"; since smile_marl 0.2 it is {moved[_full(where, key)]}"
        return ValueError(f"config {_full(where, key)}: unknown setting{hint}")
    close = suggest(key, known)
    if close:
        hint = f"; did you mean {' or '.join(_full(where, c) for c in close)}?"
    else:
        hint = f"; {where or 'the top level'} has {[_full(where, k) for k in known]}"
    return ValueError(f"config {_full(where, key)}: unknown setting{hint}")


def to_plain(node: Any) -> Any:
    """A DictConfig as plain data (interpolations resolved); anything else as it is."""
    try:
        from omegaconf import OmegaConf
    except ImportError:  # pragma: no cover - hydra comes with the train extra
        return node
    if OmegaConf.is_config(node):
        return OmegaConf.to_container(node, resolve=True)
    return node


def validate(
    schema: type[T], node: Any, where: str, *, moved: Mapping[str, str] | None = None
) -> T:
    """``node`` (a mapping: a composed group, a DictConfig, a run dir's saved group) checked
    against ``schema`` and returned as its instance: every key a field (else "unknown setting"
    with the likely ones), every value of the field's type and within its bounds, an absent key
    at its default. ``where`` is the group's key (``algo``, ``algo.cem``; ``""``: the top
    level); ``moved`` maps full keys that moved to their place now (named instead of a
    look-alike)."""
    node = to_plain(node)
    moved = moved or {}
    if not isinstance(node, Mapping):
        raise ValueError(f"config {where or '.'}: expected a group of settings, got {node!r}")
    known = fields_of(schema)
    for key in node:
        if key not in known:
            raise _unknown(where, str(key), list(known), moved)
    values = {}
    for name, (f, kind) in known.items():
        key = _full(where, name)
        if name in node:
            values[name] = _value(node[name], kind, key, f.metadata, moved)
        elif f.default is MISSING and f.default_factory is MISSING:
            raise ValueError(f"config {key}: missing (the group must set it)")
    try:
        return schema(**values)
    except ValueError as err:  # a check across fields, in the schema's __post_init__
        text = str(err)
        prefix = f"config {where}: " if where else "config: "
        raise ValueError(text if text.startswith("config ") else prefix + text) from None


def _fail(key: str, expected: str, got: Any) -> ValueError:
    return ValueError(f"config {key}: expected {expected}, got {got!r}")


def _value(
    value: Any, kind: Any, key: str, meta: Mapping[str, Any], moved: Mapping[str, str]
) -> Any:
    origin, args = typing.get_origin(kind), typing.get_args(kind)
    if type(None) in args and len(args) == 2:  # Optional[X] / X | None, the one union taken
        if value is None:
            return None
        (kind,) = [a for a in args if a is not type(None)]
        origin, args = typing.get_origin(kind), typing.get_args(kind)
    if dataclasses.is_dataclass(kind):
        return validate(kind, value, key, moved=moved)
    if kind is bool:
        if not isinstance(value, bool):
            hint = ""
            if isinstance(value, (str, int)) and str(value).lower() in _FALSY | _TRUTHY:
                hint = f"; write {key}={'true' if str(value).lower() in _TRUTHY else 'false'}"
            raise ValueError(
                f"config {key}: expected a boolean (true or false), got {value!r}{hint}"
            )
        out: Any = value
    elif kind is int:
        if not isinstance(value, int) or isinstance(value, bool):
            raise _fail(key, _span("an int", meta), value)
        out = value
    elif kind is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if not ok or not math.isfinite(value):
            raise _fail(key, _span("a number", meta), value)
        out = float(value)
    elif kind is str:
        if not isinstance(value, str):
            raise _fail(key, "a string" if not meta.get("choices") else _span("", meta), value)
        out = value
    elif origin in (list, tuple) and args and args[0] is int:
        if not isinstance(value, (list, tuple)) or not all(
            isinstance(h, int) and not isinstance(h, bool) and h > 0 for h in value
        ):
            raise _fail(key, "a list of positive ints", value)
        out = list(value)
    else:  # Any: the field's own check says what is allowed
        out = value
    _check_bounds(out, key, meta, shown=value)
    return out


def _span(what: str, meta: Mapping[str, Any]) -> str:
    if meta.get("choices"):
        return f"one of {list(meta['choices'])}"
    low, high = meta.get("low"), meta.get("high")
    if low is not None and high is not None:  # an interval: (0, 1], [0, 2147483647]
        left, right = "(" if meta.get("open_low") else "[", ")" if meta.get("open_high") else "]"
        return f"{what} in {left}{_num(low)}, {_num(high)}{right}"
    parts = []
    if meta.get("low") is not None:
        parts.append(f"{'>' if meta.get('open_low') else '>='} {_num(meta['low'])}")
    if meta.get("high") is not None:
        parts.append(f"{'<' if meta.get('open_high') else '<='} {_num(meta['high'])}")
    return f"{what} {' and '.join(parts)}".strip() if parts else what


def _num(x: float) -> str:
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e15 else repr(x)


def _check_bounds(value: Any, key: str, meta: Mapping[str, Any], *, shown: Any) -> None:
    """``value`` within the field's allowed values and bounds (``shown``: as written)."""
    choices = meta.get("choices")
    if choices and value not in choices:
        raise _fail(key, f"one of {list(choices)}", shown)
    low, high = meta.get("low"), meta.get("high")
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        too_low = low is not None and (value <= low if meta.get("open_low") else value < low)
        too_high = high is not None and (value >= high if meta.get("open_high") else value > high)
        if too_low or too_high:
            raise _fail(key, _span("an int" if isinstance(value, int) else "a number", meta), shown)
    check = meta.get("check")
    if check is not None:
        why = check(value)
        if why is not None:
            raise _fail(key, why, shown)


def store(group: str, name: str, schema: type, /, **defaults: Any) -> None:
    """Register ``schema`` with Hydra's ConfigStore as ``<group>/schema/<name>``: the node a
    config group starts from (``defaults: [schema/<name>@_here_, _self_]``); ``defaults`` set
    fields of the stored node (``loss="a2c"``)."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(group=f"{group}/schema", name=name, node=schema(**defaults))
