"""The autopilot's clock now, for refusing RSS samples stamped in the future.

The simulated receiver stamps a sample with the autopilot time of the pose it was computed at,
so no honest sample is later than the autopilot's clock now. That clock is known from
LOCAL_POSITION_NED's `time_boot_ms`, extrapolated from its arrival at the rate the clock has run
against ours since the first position (the autopilot may run its physics K times real time).
"""

from __future__ import annotations

import math
import time

from companion.flight.link import Link

__all__ = ["AutopilotClock"]

_RATE_WINDOW_S = 1.0   # wall seconds of positions before the clock's rate is trusted
_MAX_RATE = 100.0      # the rate assumed before that, and the most ever believed
_LAG_WALL_S = 0.25     # how late our own reading of LOCAL_POSITION_NED may be, wall s


class AutopilotClock:
    """`now_s()`: the autopilot's `time_boot` seconds now, or None before its first position."""

    def __init__(self, link: Link) -> None:
        self._link = link
        self._first: tuple[float, float] | None = None  # (monotonic s, boot s)

    def forget(self) -> None:
        """The autopilot restarted: its clock starts again."""
        self._first = None

    def now_s(self) -> float | None:
        p = self._link.position
        if p is None or not math.isfinite(p.boot_s):
            return None
        first = self._first
        if first is None or p.boot_s < first[1]:
            first = self._first = (p.mono, p.boot_s)
        return p.boot_s + max(0.0, time.monotonic() - p.mono) * self._rate(p.mono, p.boot_s)

    def lag_s(self) -> float:
        """Autopilot seconds our reading of its clock may lag by (a busy process reads its
        telemetry late): `_LAG_WALL_S` wall seconds at the clock's rate."""
        p = self._link.position
        return 0.0 if p is None else _LAG_WALL_S * self._rate(p.mono, p.boot_s)

    def _rate(self, mono: float, boot_s: float) -> float:
        """Autopilot seconds per wall second since the first position."""
        first = self._first
        if first is None or not math.isfinite(boot_s):
            return _MAX_RATE
        span = mono - first[0]
        rate = (boot_s - first[1]) / span if span >= _RATE_WINDOW_S else _MAX_RATE
        return min(max(rate, 0.0), _MAX_RATE)
