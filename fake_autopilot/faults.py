"""Fault injection: deliberate misbehaviour, so that a test can provoke each way a flight fails.

Every fault is off by default and named `--fault-...` on the command line; none of them is how
a real autopilot behaves on a good day, each is how one may behave on a bad one (a refused
command, a climb that stalls, a vehicle that stops answering its setpoints, a position estimate
that stops). Pure: the vehicle's state goes in, a decision comes out.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

from fake_autopilot.errors import ConfigError

__all__ = ["Faults", "parse_refusal"]


def parse_refusal(text: str) -> tuple[int, int]:
    """`CMD` or `CMD:N` (a MAV_CMD number, refused the first N times; 0 or none: always)."""
    cmd, _, count = text.partition(":")
    try:
        number, times = int(cmd), int(count) if count else 0
    except ValueError:
        raise ConfigError("--fault-refuse", text, "expected CMD or CMD:N (integers)") from None
    if not 0 <= number <= 65535 or times < 0:
        raise ConfigError("--fault-refuse", text, "CMD in 0..65535, N >= 0")
    return number, times


@dataclass(frozen=True)
class Faults:
    """The faults of one run (metres; counts)."""

    refuse: tuple[tuple[int, int], ...] = ()
    """(MAV_CMD, N): answer the command with the personality's refusal (PX4 DENIED,
    ArduPilot FAILED) the first N times it arrives, every time with N = 0."""
    no_auto_disarm: bool = False
    """Never disarm by itself (neither after touchdown nor when armed and never taken off):
    only a disarm command disarms, so a test sees who disarmed."""
    max_altitude_m: float | None = None
    """The vehicle climbs no higher than this above the floor: a take-off never completes."""
    stuck_after_m: float | None = None
    """Once it has flown this far horizontally (path length), the vehicle stops moving
    horizontally for good, whatever it is told (it still climbs, descends and lands)."""
    position_lost_after_m: float | None = None
    """Once it has flown this far horizontally, LOCAL_POSITION_NED is no longer sent (the
    estimate is lost; heartbeats and everything else go on)."""
    _refused: Counter[int] = field(default_factory=Counter, compare=False, repr=False)

    def __post_init__(self) -> None:
        for name in ("max_altitude_m", "stuck_after_m", "position_lost_after_m"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value >= 0):
                flag = "--fault-" + name.removesuffix("_m").replace("_", "-")
                raise ConfigError(flag, value, "must be a finite number >= 0")

    @property
    def any(self) -> bool:
        return bool(self.refuse or self.no_auto_disarm) or any(
            v is not None for v in (self.max_altitude_m, self.stuck_after_m,
                                    self.position_lost_after_m))

    def refuses(self, command: int) -> bool:
        """Is this arrival of `command` to be refused? (counts the refusals)"""
        for number, times in self.refuse:
            if number == command and (times == 0 or self._refused[number] < times):
                self._refused[number] += 1
                return True
        return False

    def stuck(self, flown_h_m: float) -> bool:
        return self.stuck_after_m is not None and flown_h_m >= self.stuck_after_m

    def position_lost(self, flown_h_m: float) -> bool:
        return self.position_lost_after_m is not None and flown_h_m >= self.position_lost_after_m

    def summary(self) -> dict[str, object]:
        """The faults in force, for the ready and stopped lines."""
        return {"refuse": [list(r) for r in self.refuse], "no_auto_disarm": self.no_auto_disarm,
                "max_altitude_m": self.max_altitude_m, "stuck_after_m": self.stuck_after_m,
                "position_lost_after_m": self.position_lost_after_m,
                "refused": dict(self._refused)}
