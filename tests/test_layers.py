"""The package's three layers (README "Architecture"): core ← engine ← apps, analysis a leaf of
core, and no import cycles. Every import counts, also one inside a function (a lazy import that
closes a loop still ties the two modules)."""

from __future__ import annotations

import ast
from pathlib import Path

import teleop_sim

PACKAGE = Path(teleop_sim.__file__).parent
LAYERS = ("core", "engine", "apps")  # each may import only from itself and the ones before it


def _modules() -> dict[str, Path]:
    out = {}
    for f in sorted(PACKAGE.rglob("*.py")):
        parts = list(f.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = f
    return out


def _graph() -> dict[str, set[str]]:
    mods = _modules()
    graph: dict[str, set[str]] = {}
    for name, f in mods.items():
        base = name.split(".") if f.name == "__init__.py" else name.split(".")[:-1]
        deps: set[str] = set()
        for node in ast.walk(ast.parse(f.read_text(), str(f))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    root = base[: len(base) - node.level + 1]
                    mod = ".".join(root + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                targets = [mod] + [f"{mod}.{a.name}" for a in node.names]
            else:
                continue
            for t in targets:
                while t and t not in mods:
                    t = t.rpartition(".")[0]
                # importing a module runs its parent packages' __init__: not a design choice
                if t and t != name and not name.startswith(t + "."):
                    deps.add(t)
        graph[name] = deps
    return graph


def _layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in LAYERS else None


def test_every_module_is_in_a_layer() -> None:
    loose = [m for m in _modules() if _layer(m) is None and m != "teleop_sim"]
    assert loose == []


def test_layers_import_only_downward() -> None:
    bad = []
    for module, deps in _graph().items():
        here = _layer(module)
        if here is None:
            continue
        allowed = LAYERS[: LAYERS.index(here) + 1]
        bad += [f"{module} -> {d}" for d in deps if _layer(d) not in allowed]
    assert bad == []


def test_analysis_is_a_leaf() -> None:
    bad = [f"{m} -> {d}" for m, deps in _graph().items() if m.startswith("teleop_sim.core.analysis")
           for d in deps
           if not d.startswith("teleop_sim.core.analysis") and d != "teleop_sim.core.errors"]
    assert bad == []


def test_no_import_cycles() -> None:
    graph = _graph()
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    assert cycles == []
