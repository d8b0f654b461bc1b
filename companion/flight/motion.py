"""Has a move arrived, or did a wall stop it? A pure judge fed with position updates.

Arrived: within `arrival_tol_m` of the setpoint (horizontal), heading within `yaw_tol_deg`
(a directional reading needs the right heading) and slower than `settle_mps`.

Blocked: the vehicle stands still short of the setpoint (moved less than 1 mm between updates
and slower than 2 cm/s) with the right heading, for `still_updates` updates in a row and for
`still_s` seconds. The motion alone decides: what an autopilot says about a wall (a STATUSTEXT,
if it sends one at all) plays no part, so every autopilot is judged alike. The vehicle itself
never crosses the wall: the autopilot stops it at its clearance; this only decides that the
move is over.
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
    """One move toward (north_m, east_m) at yaw_deg, judged update by update."""

    north_m: float
    east_m: float
    yaw_deg: float
    arrival_tol_m: float = 0.05
    yaw_tol_deg: float = 3.0
    settle_mps: float = 0.2
    still_updates: int = 5
    still_s: float = 0.25
    _still: int = 0
    _still_since: float | None = None
    _last: tuple[float, float] | None = None
    updates: int = 0
    error_m: float = field(default=math.inf)

    def update(self, p: Position, yaw_deg: float | None) -> Literal["arrived", "blocked"] | None:
        """Judge one position update (`p.mono` on the monotonic clock); None: still moving."""
        self.updates += 1
        self.error_m = math.hypot(p.north_m - self.north_m, p.east_m - self.east_m)
        yaw_ok = yaw_deg is None or angle_diff_deg(yaw_deg, self.yaw_deg) <= self.yaw_tol_deg
        if self.error_m <= self.arrival_tol_m and yaw_ok and p.speed_mps < self.settle_mps:
            return "arrived"
        xy = (p.north_m, p.east_m)
        moved = self._last is None or math.dist(xy, self._last) > 1e-3
        self._last = xy
        if moved or p.speed_mps > 0.02 or not yaw_ok:
            self._still, self._still_since = 0, None
            return None
        self._still += 1
        if self._still_since is None:
            self._still_since = p.mono
        if self._still >= self.still_updates and self.error_m > self.arrival_tol_m and \
                p.mono - self._still_since >= self.still_s:
            return "blocked"
        return None
