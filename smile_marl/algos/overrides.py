"""``smile-train``'s command line, checked before Hydra composes it, so that the schemas say what
is wrong first (``config algo.lrr: unknown setting; did you mean algo.lr?``) in one line.

:func:`check_command_line` parses the overrides with Hydra's own parser, imports the plugins that
``plugins=`` names (their rules' schemas and their DoI methods are then registered for the
composition), composes the config groups the command chooses (``algo=cem``, ``doi=podt``, your
``hydra.searchpath``), applies the key overrides to that config as plain data and checks every
section against its schema (:func:`smile_marl.algos.config.check_sections`). What no schema can
say (an unknown group option, an override Hydra cannot parse) is Hydra's message on one line.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "GROUPS", "check_command_line", "compose_or_say_why", "is_group_choice", "load_named_plugins",
]  # fmt: skip

#: the config groups of config.yaml (an override ``<group>=<option>`` chooses an option)
GROUPS = ("env", "algo", "doi", "logger", "collector")


def is_group_choice(key: str) -> bool:
    """``key`` of an override chooses a config group's option (``algo``, ``algo/schema``) or is
    Hydra's own (``hydra.searchpath``, ``hydra/launcher``), not a setting."""
    return key in GROUPS or "/" in key or key == "hydra" or key.startswith("hydra.")


def compose_or_say_why(overrides: list[str]) -> Any:
    """The config Hydra composes from ``overrides``; its errors (an unknown group option, an
    override it cannot parse) as one ValueError line, not Hydra's report."""
    from hydra import compose, initialize_config_dir
    from hydra.errors import HydraException

    from smile_marl.algos.config import CONFIG_DIR

    try:
        with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
            return compose("config", overrides=overrides)
    except HydraException as err:
        known = _unregistered_schema(str(err))
        if known is not None:
            raise ValueError(known) from None
        lines = [ln.strip() for ln in str(err).splitlines() if ln.strip()]
        if "Config search path:" in lines:  # an unknown option: keep the options, not the path
            lines = lines[: lines.index("Config search path:")]
        parts: list[str] = []
        for ln in (ln for ln in lines if not ln.startswith("See https://")):
            if parts and parts[-1].endswith(":"):  # a list under a heading: one item per line
                parts[-1] += f" {ln}"
            elif parts and ": " in parts[-1] and parts[-1].split(": ")[0].startswith("Available"):
                parts[-1] += f", {ln}"
            else:
                parts.append(ln.rstrip("."))
        text = "; ".join(parts).replace("In 'config': ", "")
        raise ValueError(f"config: {text}") from None


def _unregistered_schema(text: str) -> str | None:
    """A group that starts from a rule's schema that no imported module registered."""
    import re

    from smile_marl.algos.rules import rule_names

    found = re.search(r"Could not load '(\w+)/schema/(\w+)'", text)
    if not found:
        return None
    group, name = found.groups()
    return (
        f"config {group}.loss: no learning rule {name!r} is registered (the group starts from "
        f"its schema, {group}/schema/{name}): name the plugin that registers it in "
        f"plugins=[…]; registered: {rule_names()}"
    )


def _composed_here(arg: str) -> bool:
    """Overrides that a composition outside Hydra's app takes: all but Hydra's own, except its
    search path (your config folders: ``hydra.searchpath=[file:///path/to/configs]``)."""
    key = arg.lstrip("+~")
    return not key.startswith("hydra.") or key.startswith("hydra.searchpath=")


def _parse(args: list[str]) -> list[Any]:
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    try:
        return OverridesParser.create().parse_overrides(overrides=args)
    except HydraException as err:
        text = " ".join(ln.strip() for ln in str(err).splitlines() if ln.strip())
        raise ValueError(f"config: {text}") from None


def _apply(plain: dict[str, Any], override: Any) -> None:
    """One key override applied to ``plain`` (the composed config as plain data)."""
    *head, last = override.key_or_group.split(".")
    node: Any = plain
    for part in head:
        if not isinstance(node, dict):
            return  # a key under a value: the section's check names it
        node = node.setdefault(part, {})
    if not isinstance(node, dict):
        return
    if override.is_delete():
        node.pop(last, None)
    else:
        node[last] = override.value()


def load_named_plugins(args: list[str]) -> list[Any]:
    """Import the plugins that a ``plugins=[…]`` override names (before Hydra composes: a
    plugin's config group may start from its rule's schema); returns the parsed overrides."""
    from smile_marl.plugins import load_plugins

    parsed = _parse([a for a in args if _composed_here(a)])
    for o in parsed:
        if o.key_or_group == "plugins" and not o.is_delete() and not o.is_sweep_override():
            load_plugins(o.value())
    return parsed


def check_command_line(args: list[str]) -> None:
    """Check a plain run's command line (no ``--help``, ``--cfg``, ``-m``) before Hydra composes
    it; a ValueError naming the key and what was expected, with the likely keys for a typo."""
    from omegaconf import OmegaConf

    from smile_marl.algos.config import check_doi_keys, check_sections

    args = [a for a in args if _composed_here(a)]
    parsed = load_named_plugins(args)  # before the groups compose: their schemas register
    settings = [o for o in parsed if not is_group_choice(o.key_or_group)]
    choices = [o.input_line for o in parsed if is_group_choice(o.key_or_group)]
    base = compose_or_say_why(choices)
    plain = OmegaConf.to_container(base, resolve=False)
    assert isinstance(plain, dict)
    for o in settings:
        if o.is_sweep_override() or "${" in str(o.input_line):
            continue  # a sweep (each value checked in its job) or an interpolation
        _apply(plain, o)
    sections = check_sections(OmegaConf.create(plain))
    check_doi_keys(sections.doi.method, sections.doi.kwargs)  # (torch-free for shipped methods)
    compose_or_say_why(args)  # what no schema says (an override without its + …), in one line
