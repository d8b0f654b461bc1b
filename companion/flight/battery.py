"""The autopilot's battery as the flight believes it, and how long it lasts (pure: no I/O).

Readings come from SYS_STATUS (`battery_remaining` %, `voltage_battery` mV, `current_battery`
cA) and BATTERY_STATUS (battery `id` 0: the same three, the cell voltages summed, and the
optional `time_remaining` s). MAVLink's "unknown" values (-1, UINT16_MAX, 0 for
`time_remaining`) read as None; anything else out of range is refused field by field and
counted by reason (`BATTERY_REFUSALS`), so a glitch never reaches the estimate and never raises.

`BatteryGauge` turns the readings into seconds until the charge falls to a floor: the level is
the median of the last three readings (one glitch is outvoted), taken one point low (the
percentage is whole, rounded or truncated); the drain rate an upper bound measured since the
gauge began, `(first - level + 1 %) / elapsed` on the autopilot's clock (the true drop is at
most one point more than the one seen); and, if the autopilot reports its own
`time_remaining`, the smaller of the two estimates. No rate is claimed before `min_span_s` of
readings. Rate and time are taken as of the median reading's time and aged to the latest one.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

__all__ = ["BATTERY_REFUSALS", "BatteryGauge", "BatteryReading", "battery_status_reading",
           "sys_status_reading"]

UINT16_UNKNOWN = 65535
MAX_VOLTAGE_V = 100.0       # no multirotor pack is above 24 cells (about 100 V)
MAX_CURRENT_A = 500.0
MAX_TIME_REMAINING_S = 24 * 3600

BATTERY_REFUSALS = ("battery_remaining_out_of_range", "battery_voltage_out_of_range",
                    "battery_current_out_of_range", "battery_time_out_of_range")
"""Reasons a battery field is refused (`TelemetryGate.refused`)."""


@dataclass(frozen=True)
class BatteryReading:
    """One battery report: None where the autopilot says unknown or the value was refused.

    `boot_s` is the autopilot's clock when it arrived (the last LOCAL_POSITION_NED's), `source`
    the message it came from."""

    remaining_pct: float | None
    voltage_v: float | None
    current_a: float | None
    time_remaining_s: float | None = None
    boot_s: float = math.nan
    source: str = "SYS_STATUS"

    def json(self) -> dict[str, float | None]:
        """The reading for a status, event or record (rounded)."""
        def r(v: float | None, nd: int) -> float | None:
            return None if v is None else round(v, nd)
        return {"pct": r(self.remaining_pct, 1), "voltage_v": r(self.voltage_v, 3),
                "current_a": r(self.current_a, 2)}


def _pct(value: float, refused: list[str]) -> float | None:
    if value == -1:
        return None
    if not (math.isfinite(value) and 0 <= value <= 100):
        refused.append("battery_remaining_out_of_range")
        return None
    return float(value)


def _volts(millivolts: float, refused: list[str]) -> float | None:
    if millivolts == UINT16_UNKNOWN:
        return None
    if not (math.isfinite(millivolts) and 0 < millivolts / 1000 <= MAX_VOLTAGE_V):
        refused.append("battery_voltage_out_of_range")
        return None
    return millivolts / 1000.0


def _amps(centiamps: float, refused: list[str]) -> float | None:
    if centiamps == -1:
        return None
    if not (math.isfinite(centiamps) and 0 <= centiamps / 100 <= MAX_CURRENT_A):
        refused.append("battery_current_out_of_range")
        return None
    return centiamps / 100.0


def sys_status_reading(remaining: float, voltage_mv: float, current_ca: float,
                       boot_s: float = math.nan) -> tuple[BatteryReading, list[str]]:
    """SYS_STATUS's battery fields as a reading, and the reasons of the fields refused."""
    refused: list[str] = []
    reading = BatteryReading(_pct(remaining, refused), _volts(voltage_mv, refused),
                             _amps(current_ca, refused), None, boot_s, "SYS_STATUS")
    return reading, refused


def battery_status_reading(remaining: float, cell_mv: list[float], current_ca: float,
                           time_remaining_s: float = 0,
                           boot_s: float = math.nan) -> tuple[BatteryReading, list[str]]:
    """BATTERY_STATUS's fields as a reading (the cells' voltages summed; UINT16_MAX cells are
    unused), and the reasons of the fields refused."""
    refused: list[str] = []
    cells = [v for v in cell_mv if v != UINT16_UNKNOWN]
    voltage = _volts(sum(cells), refused) if cells else None
    left: float | None = None
    if time_remaining_s != 0:
        if math.isfinite(time_remaining_s) and 0 < time_remaining_s <= MAX_TIME_REMAINING_S:
            left = float(time_remaining_s)
        else:
            refused.append("battery_time_out_of_range")
    reading = BatteryReading(_pct(remaining, refused), voltage, _amps(current_ca, refused),
                             left, boot_s, "BATTERY_STATUS")
    return reading, refused


@dataclass
class BatteryGauge:
    """Seconds (autopilot clock) until the charge falls to a floor, from the readings so far."""

    quantum_pct: float = 1.0
    """The resolution of `battery_remaining` (whole percent on the wire)."""
    min_span_s: float = 10.0
    """Autopilot seconds of readings before a drain rate is claimed."""
    first: tuple[float, float] | None = None
    """(boot s, level %) when the gauge began."""
    recent: deque[tuple[float, float]] = field(default_factory=lambda: deque(maxlen=3))
    time_remaining_s: float | None = None
    """The autopilot's own estimate, with the reading it came with (None: not reported)."""

    def add(self, reading: BatteryReading) -> None:
        """A reading; ignored without a level or a time. A clock that goes back (the autopilot
        restarted) starts the gauge again."""
        pct, t = reading.remaining_pct, reading.boot_s
        if pct is None or not math.isfinite(t):
            return
        if self.recent and t < self.recent[-1][0] - 1.0:
            self.first = None
            self.recent.clear()
        if self.first is None:
            self.first = (t, pct)
        self.recent.append((t, pct))
        self.time_remaining_s = reading.time_remaining_s

    def _median(self) -> tuple[float, float] | None:
        """The reading (boot s, %) whose level is the median of the last three (the latest of
        equal ones)."""
        if not self.recent:
            return None
        ranked = sorted(self.recent, key=lambda r: (r[1], -r[0]))
        return ranked[(len(ranked) - 1) // 2] if len(ranked) != 2 else max(ranked)

    @property
    def level_pct(self) -> float | None:
        """The charge (%) as the median of the last three readings says."""
        median = self._median()
        return None if median is None else median[1]

    def drain_pct_per_s(self) -> float | None:
        """An upper bound of the drain rate (% per autopilot second), None before `min_span_s`."""
        median = self._median()
        if self.first is None or median is None:
            return None
        span = median[0] - self.first[0]
        if span < self.min_span_s:
            return None
        return max(self.first[1] - median[1], 0.0) / span + self.quantum_pct / span

    def seconds_to(self, floor_pct: float) -> float | None:
        """Autopilot seconds from the latest reading until the level reaches `floor_pct` (0 at
        or below it); None while no rate is known."""
        median = self._median()
        if median is None:
            return None
        level = median[1] - self.quantum_pct  # the least the true charge may be
        if level <= floor_pct:
            return 0.0
        rate = self.drain_pct_per_s()
        age = self.recent[-1][0] - median[0]  # the median's reading is this much older
        ours = None if rate is None else max(0.0, (level - floor_pct) / rate - age)
        theirs = None if self.time_remaining_s is None or median[1] <= 0 else \
            self.time_remaining_s * (level - floor_pct) / median[1]
        known = [s for s in (ours, theirs) if s is not None]
        return min(known) if known else None
