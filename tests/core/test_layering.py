"""Who may import whom (each package's README), and no import cycle, checked on the source.

Every import statement counts, those inside functions too: a cycle hidden in a function is
still a cycle (it only fails later, and only sometimes).
"""

from __future__ import annotations

import ast
import functools
from collections.abc import Iterator
from pathlib import Path

from testkit import REPO

PACKAGES = ("rf_world", "fake_autopilot", "companion", "sar_common", "rf_receiver")

KNOWN_CYCLES: set[frozenset[str]] = set()  # none: any cycle fails


def modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in (REPO / pkg).rglob("*.py"):
            parts = path.relative_to(REPO).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            out[name] = path
    return out


def imported(name: str, path: Path) -> Iterator[str]:
    """Every dotted name `name` imports (absolute or relative, anywhere in the file)."""
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                here = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
                up = here[:len(here) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            yield base
            yield from (f"{base}.{a.name}" for a in node.names)


@functools.cache
def graph() -> dict[str, set[str]]:
    """module -> the project modules it imports (read once per test session)."""
    mods = modules()

    def owner(dotted: str) -> str | None:
        while dotted and dotted not in mods:
            dotted = dotted.rpartition(".")[0]
        return dotted or None

    out: dict[str, set[str]] = {}
    for name, path in mods.items():
        targets = {owner(d) for d in imported(name, path) if d.split(".")[0] in PACKAGES}
        out[name] = {t for t in targets if t is not None and t != name}
    return out


def cycles(g: dict[str, set[str]]) -> list[frozenset[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    found: list[frozenset[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(g[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(frozenset(comp))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return found


def imports_of(prefix: str, g: dict[str, set[str]]) -> dict[str, set[str]]:
    return {m: t for m, t in g.items() if m == prefix or m.startswith(prefix + ".")}


def offenders(prefix: str, forbidden: tuple[str, ...]) -> list[str]:
    g = graph()
    return sorted(f"{m} -> {t}" for m, ts in imports_of(prefix, g).items() for t in ts
                  if t.split(".")[0] in forbidden or any(t.startswith(f + ".") or t == f
                                                         for f in forbidden))


def test_sar_common_imports_none_of_the_three() -> None:
    assert offenders("sar_common", ("rf_world", "fake_autopilot", "companion",
                                    "rf_receiver")) == []


def test_the_real_receiver_imports_nothing_of_the_world_the_autopilot_or_the_companion() -> None:
    """rf-receiver runs on the vehicle beside companion fly: sar_common only."""
    assert offenders("rf_receiver", ("rf_world", "fake_autopilot", "companion")) == []


def test_rf_world_imports_neither_the_autopilot_nor_the_companion() -> None:
    assert offenders("rf_world", ("fake_autopilot", "companion")) == []


def test_the_autopilot_imports_nothing_of_the_companion() -> None:
    assert offenders("fake_autopilot", ("companion",)) == []


SEARCHER_PLAN = "companion.flight.flyer"
"""The one flight module that may import rf_world: a searcher flies on the building's plan and
may use rf_world's geometry and radio model on it (docs/DESIGN.md section 1); it reads the
mission with `victim.position` removed. The cell policies' flight never imports it
(test_fly_cli runs it with rf_world unimportable)."""


def test_the_flight_path_imports_nothing_of_the_simulation() -> None:
    for part in ("companion.flight", "companion.policy", "companion.world", "companion.ground"):
        found = offenders(part, ("rf_world", "fake_autopilot", "companion.training",
                                 "companion.evaluation", "companion.sil",
                                 "companion.reproduce"))
        found = [f for f in found if not (f.startswith(SEARCHER_PLAN + " -> rf_world.") or
                                          f == f"{SEARCHER_PLAN} -> rf_world")]
        assert found == [], part


def test_only_the_searchers_plan_reaches_the_simulation_from_the_flight() -> None:
    """What the searcher module imports of rf_world: the mission schema, its compiled form
    and its error only."""
    reached = {f.split(" -> ")[1] for f in offenders(SEARCHER_PLAN, ("rf_world",))}
    assert reached <= {"rf_world.mission", "rf_world.compiled", "rf_world.errors"}, reached


def test_no_import_cycle() -> None:
    found = cycles(graph())
    assert [sorted(c) for c in found if c not in KNOWN_CYCLES] == []


def test_the_cycle_finder_finds_a_cycle_in_a_function(tmp_path: Path) -> None:
    """rf_world.mission used to import rf_world.geometry inside a function, and geometry
    imported mission at the top: the finder must see such a cycle."""
    assert cycles({"a": {"b"}, "b": {"a"}, "c": {"a"}}) == [frozenset({"a", "b"})]
    source = tmp_path / "mission.py"
    source.write_text("def f():\n    from .geometry import X\n")
    assert {"rf_world.geometry", "rf_world.geometry.X"} <= set(
        imported("rf_world.mission", source))


MAX_MODULE_LINES = 500


def test_no_package_module_is_over_500_lines() -> None:
    """Modules of a few hundred lines with names that say what they hold (STYLE)."""
    long = {name: n for name, path in modules().items()
            if (n := len(path.read_text(encoding="utf-8").splitlines())) > MAX_MODULE_LINES}
    assert long == {}
