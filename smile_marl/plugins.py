"""Your own DoI methods and learning rules, loaded by ``smile-train`` without editing smile_marl.

A plugin is a Python module, named by its import name (``my_lab.smile_ext``) or by the path of a
``.py`` file, that registers what it adds when it is imported
(:func:`smile_marl.coordination.register`, :func:`smile_marl.algos.rules.register_rule`).
``smile-train plugins=[my_plugin.py]`` imports the plugins before the config is checked, so
``doi.method=`` and ``algo.loss=`` can name what they register; their config groups come from
your own config folder (``hydra.searchpath=[file:///path/to/configs]``).

A run dir's ``config.yaml`` records its plugins, but nothing that reads a run dir imports them
(that would run code named by whoever wrote the dir): ``smile-explain --plugin`` and
``load_trained(..., plugins=...)`` import the ones you name.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

__all__ = ["load_plugins"]


def _check(plugins: Any, where: str) -> list[str]:
    if plugins is None:
        return []
    if isinstance(plugins, str):
        plugins = None  # one name where a list belongs: say so, do not split it into letters
    elif not isinstance(plugins, Sequence):
        try:  # an OmegaConf ListConfig is a Sequence only once converted
            plugins = list(plugins)
        except TypeError:
            plugins = None
    if plugins is None or not all(isinstance(p, str) and p for p in plugins):
        raise ValueError(
            f"{where}: expected a list of module names or .py paths, e.g. [my_plugin.py]"
        )
    return list(plugins)


def load_plugins(plugins: Any, *, where: str = "config plugins") -> list[ModuleType]:
    """Import each plugin (a module name, or a path ending in ``.py``) once, in order.

    Raises:
        ValueError: one line naming the plugin and why it could not be imported (no such
            module or file, or the exception its import raised).
    """
    modules = []
    for name in _check(plugins, where):
        try:
            modules.append(_import(name))
        except Exception as err:
            first = str(err).splitlines()[0] if str(err) else ""
            raise ValueError(
                f"{where}: cannot import {name!r} ({type(err).__name__}: {first})"
            ) from err
    return modules


def _import(name: str) -> ModuleType:
    if not name.endswith(".py"):
        return importlib.import_module(name)
    path = Path(name).expanduser().resolve()
    if not path.is_file():
        raise FileNotFoundError(f"no such file {str(path)!r}")
    key = f"smile_marl_plugin_{path.stem}_{hashlib.sha1(str(path).encode()).hexdigest()[:8]}"
    if key in sys.modules:  # imported already: registering twice would be an error
        return sys.modules[key]
    spec = importlib.util.spec_from_file_location(key, path)
    if spec is None or spec.loader is None:
        raise ImportError(f"{str(path)!r} is not an importable Python file")
    module = importlib.util.module_from_spec(spec)
    sys.modules[key] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[key]
        raise
    return module
