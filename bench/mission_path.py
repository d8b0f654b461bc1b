"""The mission's path from the flight's searcher builder: where the mission goes, and how often
it comes back to a module it has already left.

Traces `companion.flight.flyer.build_searcher(KIND, MISSION)` with an empty cache (the plan model
is built), recording every call of the project's code that receives the mission, parsed
(`rf_world.mission.Mission`) or compiled (`rf_world.compiled.CompiledMission`), except the
getters of their properties (reading a part is not deriving it). Consecutive
calls in one module are one stay; a stay in a module the mission had already left is a return
(returns = stays - modules). A mission compiled once and handed on as parts comes back seldom.

    python bench/mission_path.py missions/floorplan2.yaml --kind descent
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

PROJECT = ("rf_world", "companion", "sar_common")


def trace_build(mission_path: str, kind: str) -> dict[str, Any]:
    """Stays, modules and returns of the mission on `build_searcher(kind, mission_path)`."""
    from rf_world.mission import Mission

    carriers: tuple[type, ...] = (Mission,)
    try:
        from rf_world.compiled import CompiledMission
        carriers = (Mission, CompiledMission)
    except ImportError:  # a tree from before the compiled mission
        pass
    try:
        from companion.flight.flyer import build_searcher
    except ImportError:  # a tree from before flight/searchers.py was renamed
        from companion.flight.searchers import build_searcher  # type: ignore[no-redef]

    # A property of the mission is read, not derived: its getter is not a stay.
    getters = {v.fget.__code__ for c in carriers for k in dir(c)
               if isinstance(v := getattr(c, k, None), property) and v.fget is not None}
    calls: list[tuple[str, str]] = []

    def tracer(frame: Any, event: str, arg: Any) -> None:
        if event != "call":
            return None
        module = frame.f_globals.get("__name__", "")
        if not module.startswith(PROJECT):
            return None
        code = frame.f_code
        if code in getters:
            return None
        names = code.co_varnames[:code.co_argcount + code.co_kwonlyargcount]
        if any(isinstance(frame.f_locals.get(n), carriers) for n in names):
            calls.append((module, code.co_name))
        return None

    sys.setprofile(None)
    sys.settrace(tracer)
    try:
        build_searcher(kind, mission_path, policy=None)
    finally:
        sys.settrace(None)
    stays: list[tuple[str, list[str]]] = []
    for module, func in calls:
        if stays and stays[-1][0] == module:
            stays[-1][1].append(func)
        else:
            stays.append((module, [func]))
    modules = {m for m, _ in stays}
    return {"calls": len(calls), "stays": len(stays), "modules": len(modules),
            "returns": len(stays) - len(modules),
            "path": [f"{m}: {', '.join(dict.fromkeys(f))}" for m, f in stays]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mission")
    ap.add_argument("--kind", default="descent", help="searcher kind (default descent)")
    ap.add_argument("--json", help="write the figures here")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as cache:
        os.environ["SAR_CACHE_DIR"] = cache  # a cold cache: the plan model is built
        out = trace_build(args.mission, args.kind)
    print(f"{args.mission} ({args.kind}): {out['calls']} calls, {out['stays']} stays in "
          f"{out['modules']} modules, {out['returns']} returns to a module already left")
    for line in out["path"]:
        print(f"  {line}")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
