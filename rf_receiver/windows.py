"""Frames heard, aggregated per step window: the median power and the frame count per sender.

Window k covers capture time [t0 + k w, t0 + (k + 1) w), t0 being the first frame's time.
Every window closed gives one reading per sender the receiver follows: the senders named by
`--mac` always, the others while they were heard in the last `forget_s`. A sender with no
frame in a window gets a reading with no power (`rss_dbm` None, JSON null), as rf-world
publishes below its sensitivity. Pure: no clock, no I/O; the shell says when time has passed.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass, field

from rf_receiver.frames import Heard

__all__ = ["Reading", "Windows"]


@dataclass(frozen=True)
class Reading:
    """One sender in one window: its end (capture s since t0), median dBm or None, frames."""

    t_end: float
    tx_id: str
    rss_dbm: float | None
    count: int
    frequency_hz: float | None


@dataclass
class _Sender:
    last_t: float
    frequency_hz: float | None = None
    values: list[float] = field(default_factory=list)


class Windows:
    """Aggregator of one capture; feed frames in time order with `add`, time with `close_until`."""

    def __init__(self, *, window_s: float, always: frozenset[str] = frozenset(),
                 forget_s: float = 30.0) -> None:
        if not (math.isfinite(window_s) and window_s > 0):
            raise ValueError(f"window must be > 0 s, got {window_s}")
        if not (math.isfinite(forget_s) and forget_s >= window_s):
            raise ValueError(f"forget_s must be >= the window ({window_s} s), got {forget_s}")
        self.window_s = window_s
        self.forget_s = forget_s
        self.t0: float | None = None
        self._index = 0
        self._senders: dict[str, _Sender] = {m: _Sender(last_t=-math.inf) for m in always}
        self._always = always
        self.late = 0
        """Frames older than the open window (out of order in the capture), dropped."""

    def start(self, t0: float) -> None:
        """Start the first window at `t0` (else at the first frame's time); later: no-op."""
        if self.t0 is None:
            self.t0 = t0

    def window_end(self) -> float | None:
        """Capture time at which the open window closes (None before the first frame)."""
        return None if self.t0 is None else self.t0 + (self._index + 1) * self.window_s

    def add(self, heard: Heard) -> list[list[Reading]]:
        """Take one frame; the windows it closed (each a list of readings), oldest first."""
        self.start(heard.t)
        closed = self.close_until(heard.t)
        t0 = heard.t if self.t0 is None else self.t0
        if heard.t < t0 + self._index * self.window_s:
            self.late += 1
            return closed
        s = self._senders.setdefault(heard.tx_id, _Sender(last_t=heard.t))
        s.last_t = heard.t
        s.values.append(heard.dbm)
        if heard.frequency_hz is not None:
            s.frequency_hz = heard.frequency_hz
        return closed

    def close_until(self, t: float) -> list[list[Reading]]:
        """Close every window that ended at or before capture time `t`."""
        out: list[list[Reading]] = []
        while (end := self.window_end()) is not None and end <= t:
            out.append(self._close(end))
        return out

    def flush(self) -> list[Reading]:
        """Close the open window (the end of a capture); [] before the first frame."""
        end = self.window_end()
        return [] if end is None else self._close(end)

    def _close(self, end: float) -> list[Reading]:
        relative_end = (self._index + 1) * self.window_s   # end - t0, without rounding
        readings = []
        for tx_id in sorted(self._senders):
            s = self._senders[tx_id]
            if not s.values and tx_id not in self._always and end - s.last_t > self.forget_s:
                continue
            readings.append(Reading(t_end=relative_end, tx_id=tx_id,
                                    rss_dbm=statistics.median(s.values) if s.values else None,
                                    count=len(s.values), frequency_hz=s.frequency_hz))
            s.values = []
        for tx_id in [m for m, s in self._senders.items()
                      if m not in self._always and end - s.last_t > self.forget_s]:
            del self._senders[tx_id]
        self._index += 1
        return readings
