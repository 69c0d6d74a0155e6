"""The package's layers, read from the source (ast): no import circle, and each wing imports only what its
``__init__`` docstring allows (``src/ftnet/__init__.py`` lists the layers). Every import counts: at module level,
inside functions and under ``TYPE_CHECKING``."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"

# wing -> the other parts of ftnet it may import (its own modules always)
ALLOWED = {
    "ftnet.envs": {"ftnet.config", "ftnet.capture"},
    "ftnet.learning": {"ftnet.config", "ftnet.capture"},
    "ftnet.evaluation": {"ftnet.envs", "ftnet.learning", "ftnet.config", "ftnet.capture", "ftnet.cli", "ftnet.registry"},
    "ftnet.perf": {"ftnet.envs", "ftnet.learning", "ftnet.evaluation", "ftnet.config", "ftnet.capture", "ftnet.cli",
                   "ftnet.registry"},
    # a deployment: the robot's constants, the observation layout, the fault model and, for the simulated robot,
    # the scene; never learning or evaluation (its runtime must run without the training stack)
    "ftnet.deploy": {"ftnet.config", "ftnet.cli", "ftnet.go1", "ftnet.envs.layout", "ftnet.envs.math",
                     "ftnet.envs.faults", "ftnet.envs.fault_specs", "ftnet.envs.scene", "ftnet.envs.terrain"},
    # the configs do not import what they configure: only the robot's constants, the bottom floor
    "ftnet.config": {"ftnet.go1"},
    "ftnet.capture": set(),
    "ftnet.go1": set(),
}
for _wing in ALLOWED:  # the robot's constants are the bottom floor: every wing may read them
    if _wing != "ftnet.go1":
        ALLOWED[_wing].add("ftnet.go1")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in (SRC / "ftnet").rglob("*.py")}


def resolve(name: str, known: dict[str, Path]) -> str | None:
    """The ftnet module ``name`` refers to (a module, or the package holding it), or None outside ftnet."""
    while name and name not in known:
        name = name.rpartition(".")[0]
    return name or None


def import_graph() -> dict[str, set[str]]:
    known = modules()
    graph: dict[str, set[str]] = {}
    for mod, path in known.items():
        edges = graph.setdefault(mod, set())
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                base = node.module
                if node.level:  # relative: from the package of this module
                    pkg = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
                    for _ in range(node.level - 1):
                        pkg = pkg.rpartition(".")[0]
                    base = f"{pkg}.{base}"
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names]
            for t in targets:
                r = resolve(t, known) if t.startswith("ftnet") else None
                if r is not None and r != mod and not mod.startswith(r + "."):  # a package's own __init__ is no edge
                    edges.add(r)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def wing(mod: str) -> str | None:
    return next((w for w in ALLOWED if mod == w or mod.startswith(w + ".")), None)


def test_no_import_circle():
    assert cycles(import_graph()) == []


def test_each_wing_imports_only_what_its_layer_allows():
    bad = []
    for mod, deps in import_graph().items():
        w = wing(mod)
        if w is None:
            continue
        for d in deps:
            if wing(d) != w and not any(d == a or d.startswith(a + ".") for a in ALLOWED[w]):
                bad.append(f"{mod} -> {d}")
    assert bad == []


def test_the_checker_sees_a_circle_and_a_wrong_way_import(tmp_path):
    """The checker itself, on hand-made graphs: a -> b -> c -> a is one circle; envs -> learning is against the
    direction."""
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []
    assert wing("ftnet.envs.env") == "ftnet.envs" and "ftnet.learning" not in ALLOWED["ftnet.envs"]
