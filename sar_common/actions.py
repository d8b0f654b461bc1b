"""The eight actions of the search (docs/DESIGN.md section 2): names, headings and grid steps.

Index 0..7 is N, NE, E, SE, S, SW, W, NW; action `a` flies heading `45 * a` degrees clockwise
from north, one grid step of (dx, dy) cells (x east, y north). A diagonal step covers spacing x
sqrt(2). Training, the RSS maps (one heading per action), policy files and the flight all use
this one table.
"""

from __future__ import annotations

import math

__all__ = ["ACTION_DXDY", "ACTION_NAMES", "HEADINGS_DEG", "N_ACTIONS", "step_length_m"]

ACTION_NAMES: tuple[str, ...] = ("N", "NE", "E", "SE", "S", "SW", "W", "NW")
HEADINGS_DEG: tuple[float, ...] = (0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0)
ACTION_DXDY: tuple[tuple[int, int], ...] = (
    (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1), (-1, 0), (-1, 1))
N_ACTIONS = len(ACTION_NAMES)


def step_length_m(action: int, spacing_m: float) -> float:
    """Metres flown by one step of `action` on a grid of `spacing_m`: diagonals are sqrt(2) x."""
    return spacing_m * (math.sqrt(2.0) if action % 2 else 1.0)
