"""RSS input from the receiver over Zenoh (`sar/<uav>/rf/rss`, docs/DESIGN.md section 5).

Zenoh calls back on its own threads. The callback parses the payload there (a malformed one is
logged and dropped, never fatal), stamps the wall-clock arrival on the monotonic clock and hands
the reading to the event loop with `loop.call_soon_threadsafe`. On the loop side the flight asks
for "the next reading that arrived after time T" (a fresh sample after an arrival), or the mean
of several. A sample with `"rss_dbm": null` is the receiver reporting no signal (below its
sensitivity): a valid reading, carried as None, that never counts as a silent receiver.
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import zenoh

from sar_common.zenoh import PayloadError, RssSample

__all__ = ["RssInput", "RssReading", "RssSilent", "mean_dbm"]


@dataclass(frozen=True)
class RssReading:
    """One sample and when it reached this process (`time.monotonic()` seconds)."""

    sample: RssSample
    received_mono: float


class RssSilent(TimeoutError):
    """No RSS sample arrived within the timeout."""

    def __init__(self, timeout_s: float, last_mono: float | None) -> None:
        self.timeout_s = timeout_s
        self.last_mono = last_mono
        ago = "never" if last_mono is None else f"{time.monotonic() - last_mono:.1f} s ago"
        super().__init__(f"no RSS sample for {timeout_s:g} s (last one: {ago})")


def mean_dbm(values: list[float | None]) -> float | None:
    """Mean received power of several readings, averaged in mW and returned in dBm.

    A None reading (no signal) counts as 0 mW; None when every reading is None.
    """
    if not values:
        raise ValueError("no readings to average")
    if len(values) == 1:
        return values[0]
    mw = sum(0.0 if v is None else 10.0 ** (v / 10.0) for v in values) / len(values)
    return 10.0 * math.log10(mw) if mw > 0.0 else None


class RssInput:
    """Subscriber to one drone's RSS key; readings go to the event loop that created it."""

    def __init__(self, session: zenoh.Session, key: str, *, loop: asyncio.AbstractEventLoop,
                 logger: logging.Logger) -> None:
        self.key = key
        self._session = session
        self._loop = loop
        self._log = logger
        self._subscriber: Any = None
        self._waiters: list[tuple[float, asyncio.Future[RssReading]]] = []
        self.latest: RssReading | None = None
        self._recent: collections.deque[RssReading] = collections.deque(maxlen=256)
        self.received = 0
        self.dropped = 0
        self.on_dropped: Callable[[str], None] | None = None
        """Called on the event loop with the problem of every malformed sample dropped."""

    def start(self) -> None:
        self._subscriber = self._session.declare_subscriber(self.key, self._on_sample)

    def close(self) -> None:
        if self._subscriber is not None:
            self._subscriber.undeclare()
            self._subscriber = None

    # -- Zenoh's thread ----------------------------------------------------------------------

    def _on_sample(self, sample: zenoh.Sample) -> None:
        now = time.monotonic()
        try:
            parsed = RssSample.from_json(sample.payload.to_bytes(), key=str(sample.key_expr))
        except PayloadError as exc:
            self.dropped += 1
            self._log.warning("dropped a malformed RSS sample: %s", exc)
            if self.on_dropped is not None:
                with contextlib.suppress(RuntimeError):  # a closed loop: the flight is over
                    self._loop.call_soon_threadsafe(self.on_dropped, str(exc))
            return
        with contextlib.suppress(RuntimeError):  # a closed loop: the flight is over
            self._loop.call_soon_threadsafe(self._deliver, RssReading(parsed, now))

    # -- the event loop ----------------------------------------------------------------------

    def _first_after(self, mark: float) -> RssReading | None:
        """The oldest reading kept that arrived after `mark`."""
        if self.latest is None or self.latest.received_mono <= mark:
            return None
        for reading in self._recent:
            if reading.received_mono > mark:
                return reading
        return None

    def _deliver(self, reading: RssReading) -> None:
        self.latest = reading
        self._recent.append(reading)
        self.received += 1
        if not self._waiters:
            return
        keep = []
        for after, fut in self._waiters:
            if fut.done():
                continue
            if reading.received_mono > after:
                fut.set_result(reading)
            else:
                keep.append((after, fut))
        self._waiters = keep

    async def next_after(self, after_mono: float, timeout_s: float,
                         min_t: float | None = None) -> RssReading:
        """The first reading that arrived after `after_mono` (and, with `min_t`, was taken at
        or after `min_t` on the sample's own clock); `RssSilent` after `timeout_s`."""
        loop = self._loop
        deadline = loop.time() + timeout_s
        mark = after_mono
        while True:
            reading_or_none = self._first_after(mark)
            if reading_or_none is not None:
                reading = reading_or_none
            else:
                fut: asyncio.Future[RssReading] = loop.create_future()
                self._waiters.append((mark, fut))
                try:
                    reading = await asyncio.wait_for(fut, max(0.0, deadline - loop.time()))
                except TimeoutError:
                    raise RssSilent(timeout_s, None if self.latest is None
                                    else self.latest.received_mono) from None
            if min_t is None or reading.sample.t >= min_t:
                return reading
            mark = reading.received_mono  # taken before min_t: still in the pipeline

    async def fresh(self, after_mono: float, count: int, timeout_s: float,
                    min_t: float | None = None) -> tuple[float | None, list[RssReading]]:
        """`count` consecutive readings that arrived after `after_mono`, and their mean (dBm;
        None when none of them had a signal).

        The first one is the first to arrive after `after_mono` whose timestamp is at or after
        `min_t` (the arrival on the autopilot's clock, when the receiver shares it), so a reading
        taken before an arrival is never used for the decision after it, even if it was still
        on its way.
        """
        readings: list[RssReading] = []
        mark = after_mono
        for _ in range(count):
            reading = await self.next_after(mark, timeout_s, min_t)
            readings.append(reading)
            mark = reading.received_mono
        return mean_dbm([r.sample.rss_dbm for r in readings]), readings
