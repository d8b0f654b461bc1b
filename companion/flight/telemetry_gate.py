"""What of the autopilot's telemetry is believed: checked where it enters (`Wire._handle`).

- HEARTBEAT: only an autopilot the project knows (PX4, ArduPilot) is the autopilot; a
  heartbeat claiming any other `autopilot` (99, say) is refused.
- LOCAL_POSITION_NED: every field finite, positions within 10 km, speeds within 100 m/s; and no
  jump faster than the vehicle can fly from the last position believed (`max_speed_mps` on
  the autopilot's own clock, `time_boot_ms`, plus `slack_m`). An estimator reset, a run of
  `reset_after` refused positions that agree with each other, is believed from then on.
- ATTITUDE: a finite yaw.

Refusals are counted by reason (`refused`); nothing refused reaches the flight. Pure: no
sockets, no clocks (the arrival time is handed in).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

from sar_common.mav.ids import MavAutopilot

__all__ = ["KNOWN_AUTOPILOTS", "PositionFix", "TelemetryGate"]

KNOWN_AUTOPILOTS = frozenset({int(MavAutopilot.PX4), int(MavAutopilot.ARDUPILOTMEGA)})
MAX_POSITION_M = 10_000.0
MAX_SPEED_FIELD_MPS = 100.0


@dataclass(frozen=True)
class PositionFix:
    """The fields of one LOCAL_POSITION_NED (metres, m/s, autopilot seconds)."""

    north_m: float
    east_m: float
    down_m: float
    vn_mps: float
    ve_mps: float
    vd_mps: float
    boot_s: float

    def distance_to(self, other: PositionFix) -> float:
        return math.dist((self.north_m, self.east_m, self.down_m),
                         (other.north_m, other.east_m, other.down_m))


@dataclass
class TelemetryGate:
    """Believes or refuses each piece of telemetry; counts what it refused, by reason."""

    max_speed_mps: float = 20.0
    """Faster than any indoor multirotor flies (the fake's missions fly 1 m/s)."""
    slack_m: float = 0.5
    reset_after: int = 10
    refused: Counter[str] = field(default_factory=Counter)
    resets: int = 0
    """Estimator resets believed (a run of agreeing positions after refused jumps)."""
    _last: PositionFix | None = None
    _streak: list[PositionFix] = field(default_factory=list)

    def autopilot(self, autopilot: int) -> bool:
        """Is a HEARTBEAT with this MAV_AUTOPILOT the autopilot's?"""
        if autopilot in KNOWN_AUTOPILOTS:
            return True
        self.refused["heartbeat_unknown_autopilot"] += 1
        return False

    def yaw(self, yaw_rad: float) -> bool:
        if math.isfinite(yaw_rad):
            return True
        self.refused["attitude_not_finite"] += 1
        return False

    def position(self, fix: PositionFix) -> bool:
        """Believe this position? (It becomes the reference of the next one if so.)"""
        values = (fix.north_m, fix.east_m, fix.down_m, fix.vn_mps, fix.ve_mps, fix.vd_mps)
        if not all(math.isfinite(v) for v in values):
            self.refused["position_not_finite"] += 1
            return False
        if max(abs(v) for v in values[:3]) >= MAX_POSITION_M or \
                max(abs(v) for v in values[3:]) > MAX_SPEED_FIELD_MPS:
            self.refused["position_out_of_range"] += 1
            return False
        last = self._last
        if last is None or self._reachable(last, fix) or fix.boot_s < last.boot_s - 1.0:
            # (the autopilot's clock went back: it restarted, with a new origin)
            self._believe(fix)
            return True
        self.refused["position_jump"] += 1
        streak = self._streak
        if streak and not self._reachable(streak[-1], fix):
            streak.clear()
        streak.append(fix)
        if len(streak) >= self.reset_after:
            self.resets += 1
            self._believe(fix)
            return True
        return False

    def _reachable(self, a: PositionFix, b: PositionFix) -> bool:
        dt = max(0.0, b.boot_s - a.boot_s)
        return a.distance_to(b) <= self.max_speed_mps * dt + self.slack_m

    def _believe(self, fix: PositionFix) -> None:
        self._last = fix
        self._streak.clear()
