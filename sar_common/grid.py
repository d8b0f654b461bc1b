"""Where the search grid's cells are: aligned with the take-off point, inside the plan.

Cell centres are a whole number of steps from the take-off point `uav.start` (so the start is a
cell centre and every setpoint is a whole number of steps from the MAVLink local origin,
docs/DESIGN.md section 2) and lie strictly inside the plan. The simulated world
(`rf_world.grid`) and the flight (`companion fly --mission`) both place the grid with
`align_grid`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["GridAlignment", "align_grid"]


@dataclass(frozen=True)
class GridAlignment:
    """Cell (iy, ix) has its centre at (origin_x + ix * spacing_m, origin_y + iy * spacing_m)."""

    origin_x: float
    origin_y: float
    spacing_m: float
    nx: int
    ny: int


def align_grid(size_m: tuple[float, float], spacing_m: float,
               start: tuple[float, float]) -> GridAlignment:
    """The grid of a plan of `size_m` (x, y extents, m) with cells `spacing_m` apart and a
    centre at the take-off point `start` (plan frame, m)."""
    if not spacing_m > 0:
        raise ValueError(f"grid spacing must be > 0, got {spacing_m!r}")
    w, h = size_m
    s = spacing_m
    x0, y0 = start
    ix_lo = math.floor(-x0 / s) + 1
    iy_lo = math.floor(-y0 / s) + 1
    ix_hi = math.ceil((w - x0) / s) - 1
    iy_hi = math.ceil((h - y0) / s) - 1
    return GridAlignment(origin_x=x0 + ix_lo * s, origin_y=y0 + iy_lo * s, spacing_m=s,
                         nx=ix_hi - ix_lo + 1, ny=iy_hi - iy_lo + 1)
