"""The import graph of the project's packages: no cycles, and the layering DESIGN section 1 sets.

Every module of `rf_world`, `fake_autopilot`, `companion` and `sar_common` is parsed with `ast`
(nothing is imported), and every `import` in it counts, at module level or inside a function:
a cycle through a deferred import is still a cycle a reader has to untangle.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

from testkit import REPO

PACKAGES = ("rf_world", "fake_autopilot", "companion", "sar_common")

# Known, and being broken in its own branch (issue 9, rf_world part): rf_world.geometry and
# rf_world.mission import each other. Only this exact cycle is tolerated; any other fails.
KNOWN_CYCLES = [frozenset({"rf_world.geometry", "rf_world.mission"})]


def module_name(path: Path) -> str:
    parts = list(path.relative_to(REPO).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def project_modules() -> dict[str, Path]:
    return {module_name(p): p for pkg in PACKAGES for p in sorted((REPO / pkg).rglob("*.py"))}


def imported_names(path: Path, name: str) -> Iterator[str]:
    """Every dotted name `path` imports (for `from X import Y`: X and X.Y)."""
    is_package = path.name == "__init__.py"
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".")
                base = base[:len(base) - node.level + (1 if is_package else 0)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            yield target
            yield from (f"{target}.{alias.name}" for alias in node.names)


def import_graph() -> dict[str, set[str]]:
    """Module -> the project modules it imports."""
    modules = project_modules()
    return {name: {t for t in imported_names(path, name) if t in modules and t != name}
            for name, path in modules.items()}


def cycles(graph: dict[str, set[str]]) -> list[frozenset[str]]:
    """The strongly connected components with more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[frozenset[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(frozenset(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def reachable(graph: dict[str, set[str]], start: str) -> set[str]:
    seen: set[str] = set()
    todo = [start]
    while todo:
        for w in graph[todo.pop()] - seen:
            seen.add(w)
            todo.append(w)
    return seen


def test_the_graph_sees_the_imports() -> None:
    graph = import_graph()
    assert "companion.flight.link_base" in graph["companion.flight.link_mavsdk"]
    assert "fake_autopilot.personality" in graph["fake_autopilot.core"]
    assert len(graph) > 50


def test_no_import_cycle() -> None:
    found = cycles(import_graph())
    new = [sorted(c) for c in found if c not in KNOWN_CYCLES]
    assert not new, f"import cycles: {new}"


def test_cycle_finder_finds_a_cycle() -> None:
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert cycles(graph) == [frozenset({"a", "b", "c"})]


def test_flight_path_never_imports_the_simulated_world() -> None:
    graph = import_graph()
    for name in sorted(graph):
        if name.startswith("companion.flight"):
            world = sorted(m for m in reachable(graph, name) if m.split(".")[0] == "rf_world")
            assert not world, f"{name} imports {world}"


def test_sar_common_imports_no_other_package() -> None:
    graph = import_graph()
    for name in sorted(graph):
        if name.startswith("sar_common"):
            others = sorted(m for m in graph[name] if m.split(".")[0] != "sar_common")
            assert not others, f"{name} imports {others}"
