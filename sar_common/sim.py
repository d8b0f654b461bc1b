"""The simulated clock's contract between `fake-autopilot --speed` and `companion sil --speed`."""

from __future__ import annotations

import math

__all__ = ["SPEED_MAX", "SPEED_MIN", "speed_problem"]

SPEED_MIN = 0.01
SPEED_MAX = 10000.0
"""Simulated time runs K times faster than wall time, K in [SPEED_MIN, SPEED_MAX]."""


def speed_problem(speed: float) -> str | None:
    """Why `speed` is not a valid time factor, or None."""
    if not (math.isfinite(speed) and SPEED_MIN <= speed <= SPEED_MAX):
        return f"must be between {SPEED_MIN:g} and {SPEED_MAX:g}"
    return None
