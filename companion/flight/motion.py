"""Has a move arrived, or did a wall stop it? A pure judge fed with position updates.

Arrived: heading within `yaw_tol_deg` (a directional reading needs the right heading), slower
than `settle_mps`, and either within `arrival_tol_m` of the setpoint (horizontal), or settled
(no progress toward it, below) within `settled_tol_m`: a real position controller may come to
rest a few centimetres off (ArduCopter settled 5.8 cm from a setpoint and stayed there).

Blocked: no progress toward the setpoint: for `window_s` seconds and `window_updates` updates
the distance to it shrank by less than `progress_m`, the vehicle slow and heading right, and it
is farther than `settled_tol_m`. A wall stops the vehicle at its clearance at least the
vehicle's radius plus the wall's distance to the target cell's centre away, far outside that
tolerance. The motion alone decides: what an autopilot says about a wall (a STATUSTEXT, if it
sends one at all) plays no part, so every autopilot is judged alike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from companion.flight.mavwire import Position

__all__ = ["MoveMonitor", "angle_diff_deg"]


def angle_diff_deg(a_deg: float, b_deg: float) -> float:
    """Smallest absolute difference of two headings (degrees)."""
    return abs((a_deg - b_deg + 180.0) % 360.0 - 180.0)


@dataclass
class MoveMonitor:
    """One move toward (north_m, east_m) at yaw_deg, judged update by update (metres, m/s,
    seconds on the monotonic clock of `Position.mono`)."""

    north_m: float
    east_m: float
    yaw_deg: float
    arrival_tol_m: float = 0.05
    settled_tol_m: float = 0.25
    yaw_tol_deg: float = 3.0
    settle_mps: float = 0.2
    progress_m: float = 0.005
    window_updates: int = 5
    window_s: float = 0.25
    _best_m: float = math.inf
    _since: float | None = None
    _stalled: int = 0
    updates: int = 0
    error_m: float = field(default=math.inf)

    def update(self, p: Position, yaw_deg: float | None) -> Literal["arrived", "blocked"] | None:
        """Judge one position update; None: still moving."""
        self.updates += 1
        self.error_m = math.hypot(p.north_m - self.north_m, p.east_m - self.east_m)
        yaw_ok = yaw_deg is None or angle_diff_deg(yaw_deg, self.yaw_deg) <= self.yaw_tol_deg
        slow = p.speed_mps < self.settle_mps
        if self.error_m <= self.arrival_tol_m and yaw_ok and slow:
            return "arrived"
        if self.error_m < self._best_m - self.progress_m or not yaw_ok or not slow:
            # Progress toward the target (or still turning, or fast): a new window starts.
            self._best_m = min(self._best_m, self.error_m)
            self._since, self._stalled = p.mono, 0
            return None
        self._stalled += 1
        if self._since is None:
            self._since = p.mono
        if self._stalled < self.window_updates or p.mono - self._since < self.window_s:
            return None
        return "arrived" if self.error_m <= self.settled_tol_m else "blocked"
