"""The package's import graph: no module imports another's ``_private`` name, and no two
modules import each other, directly or around a loop (imports inside functions included)."""

from __future__ import annotations

import ast
from pathlib import Path

import smile_marl

ROOT = Path(smile_marl.__file__).parent


def _graph() -> tuple[dict[str, set[str]], list[tuple[str, str, str]]]:
    mods = {}
    for f in ROOT.rglob("*.py"):
        parts = f.relative_to(ROOT.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        mods[name] = f
    graph: dict[str, set[str]] = {m: set() for m in mods}
    private = []
    for m, f in mods.items():
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("smile_marl"):
                for alias in node.names:
                    full = f"{node.module}.{alias.name}"
                    graph[m].add(full if full in mods else node.module)
                    if alias.name.startswith("_") and not alias.name.startswith("__"):
                        private.append((m, node.module, alias.name))
            elif isinstance(node, ast.Import):
                graph[m].update(a.name for a in node.names if a.name in mods)
    for m in graph:  # a package's __init__ importing its own submodules is not a cycle
        graph[m] = {t for t in graph[m] if t in mods and t != m}
    return graph, private


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_module_imports_another_modules_private_name() -> None:
    assert _graph()[1] == []


def test_the_import_graph_has_no_cycle() -> None:
    graph, _ = _graph()
    assert "smile_marl.algos.rules" in graph["smile_marl.algos.train"]  # the graph is real
    assert _cycles(graph) == []


def test_the_cycle_finder_finds_one() -> None:
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


#: what each layer may import of the package (besides itself): the run-dir layer sits below the
#: learning rules and the tools that drive or read runs, and nothing there imports back up
LAYERS = {
    "smile_marl.errors": set(),
    "smile_marl.version": set(),
    "smile_marl.runs": {"smile_marl.errors", "smile_marl.version"},
}


def test_the_runs_layer_imports_nothing_above_it() -> None:
    graph, _ = _graph()
    assert "smile_marl.runs.run_dir" in graph["smile_marl.algos.train"] or any(
        t.startswith("smile_marl.runs") for t in graph["smile_marl.algos.train"]
    )
    for layer, allowed in LAYERS.items():
        for mod, targets in graph.items():
            if mod != layer and not mod.startswith(f"{layer}."):
                continue
            above = {
                t for t in targets
                if not t.startswith(layer) and not any(t.startswith(a) for a in allowed)
            }  # fmt: skip
            assert above == set(), f"{mod} imports {sorted(above)}"
