"""Counts of the Zenoh samples an input refused, reported at most once a period.

A flood of bad samples must not become a flood of log lines and flight-log records (issue 17:
9,000 a second wrote 2.6 MB/s). Drops are counted by reason on Zenoh's threads; the consumer
(the companion's event loop, rf-world's worker) takes the counts of the last period and reports
them as one line (and, in a flight, one record).
"""

from __future__ import annotations

import threading
import time
from collections import Counter
from dataclasses import dataclass, field

__all__ = ["DROP_REASONS", "DropReport", "DropTally", "ParseBudget"]

DROP_REASONS = ("too_large", "not_json", "malformed", "out_of_range", "future", "out_of_order",
                "flood", "too_many_ids")
"""Why a sample was refused: the four of `PayloadError.reason`; `future`, stamped later than
the autopilot's clock allows; `out_of_order`, a sequence number that does not go forward for
its source; `flood`, over the input's parse budget (samples a second), dropped unread;
`too_many_ids`, a transmitter id beyond the ones the input follows (a flood of made-up ids)."""


@dataclass(frozen=True)
class DropReport:
    """The drops of one period: how many, by reason, the last problem, and the running total."""

    count: int
    reasons: dict[str, int]
    last_problem: str
    period_s: float
    total: int

    def record(self) -> dict[str, object]:
        """The fields of the flight-log record `rss_dropped`."""
        return {"count": self.count, "reasons": dict(self.reasons),
                "last_problem": self.last_problem, "period_s": round(self.period_s, 3),
                "total": self.total}

    def line(self, what: str = "RSS sample") -> str:
        """One log line: `12 RSS sample(s) dropped in 1.0 s (out_of_range 10, not_json 2; ...)`."""
        by = ", ".join(f"{k} {v}" for k, v in sorted(self.reasons.items()))
        return (f"{self.count} {what}(s) dropped in {self.period_s:.1f} s ({by}; "
                f"{self.total} in all); last: {self.last_problem}")


class ParseBudget:
    """At most `per_s` samples parsed in each wall second; beyond, `take()` says no. A flood then
    costs a counter per sample, not a parse, and the flight's own work keeps the processor."""

    def __init__(self, per_s: int) -> None:
        if per_s < 1:
            raise ValueError(f"parse budget: {per_s} samples a second must be >= 1")
        self.per_s = per_s
        self._window = time.monotonic()
        self._used = 0

    def take(self, now: float) -> bool:
        # Zenoh calls back on one thread per subscriber; a race would only blur the budget.
        if now - self._window >= 1.0:
            self._window, self._used = now, 0
        self._used += 1
        return self._used <= self.per_s


@dataclass
class DropTally:
    """Thread-safe drop counters; `add` from any thread, `take` the period's report."""

    total: int = 0
    by_reason: Counter[str] = field(default_factory=Counter)
    _period: Counter[str] = field(default_factory=Counter)
    _last_problem: str = ""
    _since: float = field(default_factory=time.monotonic)
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def add(self, reason: str, problem: str) -> None:
        if reason not in DROP_REASONS:
            raise ValueError(f"unknown drop reason {reason!r} (known: {DROP_REASONS})")
        with self._lock:
            self.total += 1
            self.by_reason[reason] += 1
            self._period[reason] += 1
            self._last_problem = problem

    def take(self) -> DropReport | None:
        """The drops since the last `take` (None if there were none); starts a new period."""
        now = time.monotonic()
        with self._lock:
            period, since = self._period, self._since
            self._period, self._since = Counter(), now
            if not period:
                return None
            return DropReport(count=sum(period.values()), reasons=dict(period),
                              last_problem=self._last_problem, period_s=now - since,
                              total=self.total)
