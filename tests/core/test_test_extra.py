"""Every test module imports with the `[test]` extra alone (the README's install line).

A test module's top-level imports of outside packages must come from the project's own
requirements and the `[test]` extra, or from what those require in turn. An optional part
(Sionna RT, MAVProxy) is imported inside a test or behind `pytest.importorskip`, so its test
is skipped cleanly where the extra is not installed.
"""

from __future__ import annotations

import ast
import importlib.metadata as md
import re
import sys
from collections.abc import Iterator
from pathlib import Path

from packaging.requirements import Requirement
from testkit import REPO

PROJECT = "uav-rf-sar"
LOCAL = {"rf_world", "fake_autopilot", "companion", "sar_common", "testkit"}


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def requirement_closure(dist: str, extras: tuple[str, ...]) -> set[str]:
    """The distributions `dist[extras]` installs: its requirements and theirs, markers applied."""
    seen: set[str] = set()
    todo: list[tuple[str, tuple[str, ...]]] = [(dist, extras)]
    while todo:
        name, want = todo.pop()
        try:
            lines = md.requires(name) or []
        except md.PackageNotFoundError:
            continue
        for line in lines:
            req = Requirement(line)
            if req.marker is not None and not any(
                    req.marker.evaluate({"extra": e}) for e in (*want, "")):
                continue
            key = _norm(req.name)
            if key not in seen:
                seen.add(key)
                todo.append((req.name, tuple(req.extras)))
    return seen


def top_level_imports(path: Path) -> Iterator[str]:
    """Top modules imported at a module's top level (not in a function, `try` or `if`)."""
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.Import):
            yield from (a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.module.split(".")[0]


def test_the_closure_follows_extras_and_markers() -> None:
    closure = requirement_closure(PROJECT, ("test",))
    assert {"numpy", "pytest", "hypothesis", "scipy"} <= closure
    assert "mavproxy" not in closure  # an extra of its own, not [test]
    assert "sionna-rt" not in closure


def test_every_test_module_imports_with_the_test_extra_alone() -> None:
    allowed = requirement_closure(PROJECT, ("test",)) | {_norm(PROJECT)}
    dists = md.packages_distributions()
    local = LOCAL | {p.stem for p in (REPO / "tests").rglob("*.py")}
    missing = []
    for path in sorted((REPO / "tests").rglob("*.py")):
        for top in top_level_imports(path):
            if top in local or top in sys.stdlib_module_names or top == "__future__":
                continue
            owners = {_norm(d) for d in dists.get(top, [])}
            if not owners & allowed:
                missing.append(f"{path.relative_to(REPO)}: {top} ({', '.join(owners) or '?'})")
    assert missing == []
