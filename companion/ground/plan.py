"""The mission's plan as the ground page draws it: walls by material, doors and windows.

Read with `companion.flight.mission_file` (the flight's reader: no rf_world on the ground
either). An opening is drawn across its host wall: the nearest wall (outer walls included)
gives its direction.
"""

from __future__ import annotations

import math
from typing import Any

from companion.flight.mission_file import FlightMission, Segment

__all__ = ["plan_json"]


def plan_json(mission: FlightMission) -> dict[str, Any]:
    """The plan for the page (plan frame metres, x east, y north)."""
    w, h = mission.size_m
    outer = mission.outer_walls
    outline = [(0.0, 0.0, w, 0.0), (w, 0.0, w, h), (w, h, 0.0, h), (0.0, h, 0.0, 0.0)]
    walls = [{"from": [x0, y0], "to": [x1, y1], "material": outer.material or "concrete",
              "thickness_m": outer.thickness_m, "outer": True} for x0, y0, x1, y1 in outline]
    walls += [{"from": [s.x0, s.y0], "to": [s.x1, s.y1], "material": s.material or "unknown",
               "thickness_m": s.thickness_m, "outer": False} for s in mission.walls]
    segments = [(x0, y0, x1, y1) for x0, y0, x1, y1 in outline] + \
        [(s.x0, s.y0, s.x1, s.y1) for s in mission.walls]
    grid = mission.grid()
    return {
        "name": mission.name, "size_m": [w, h], "walls": walls,
        "openings": [_opening(o, segments) for o in mission.openings],
        "start": list(mission.start), "found_radius_m": mission.found_radius_m,
        "grid": {"origin": [grid.origin_x, grid.origin_y], "spacing_m": grid.spacing_m,
                 "shape": [grid.ny, grid.nx]}}


def _opening(o: Segment, walls: list[tuple[float, float, float, float]]) -> dict[str, Any]:
    """A door or window as the segment of its host wall it takes up."""
    cx, cy = o.x0, o.y0
    x0, y0, x1, y1 = min(walls, key=lambda s: _distance((cx, cy), s))
    length = math.hypot(x1 - x0, y1 - y0) or 1.0
    ux, uy = (x1 - x0) / length, (y1 - y0) / length
    half = o.width_m / 2
    return {"kind": o.kind, "center": [cx, cy], "width_m": o.width_m,
            "from": [round(cx - ux * half, 3), round(cy - uy * half, 3)],
            "to": [round(cx + ux * half, 3), round(cy + uy * half, 3)]}


def _distance(p: tuple[float, float], s: tuple[float, float, float, float]) -> float:
    """Distance (m) from point `p` to segment `s`."""
    x0, y0, x1, y1 = s
    dx, dy = x1 - x0, y1 - y0
    n = dx * dx + dy * dy
    t = 0.0 if n == 0 else max(0.0, min(1.0, ((p[0] - x0) * dx + (p[1] - y0) * dy) / n))
    return math.hypot(p[0] - (x0 + t * dx), p[1] - (y0 + t * dy))
