"""RSS input from the receiver over Zenoh (`sar/<uav>/rf/rss`, docs/DESIGN.md section 5).

Zenoh calls back on its own threads. The callback parses the payload there and refuses what
is not a reading (malformed, out of range, stamped in the future, a sequence number that does
not go forward for its source): counted by reason and reported at most once per `report_s`
(`sar_common.drops`), never fatal. A good one is stamped with its wall-clock arrival on the
monotonic clock and handed to the event loop with `loop.call_soon_threadsafe`. On the loop
side the flight asks for "the next reading that arrived after time T" (a fresh sample after an
arrival), or the mean of several. A sample with `"rss_dbm": null` is the receiver reporting no
signal (below its sensitivity): a valid reading, carried as None, that never counts as a silent
receiver.

Samples tagged with a `tx_id` (several phones, docs/DESIGN.md section 5) also go, per id, into
`phones` (`companion.flight.rss_phones.PhoneReadings`), which the search reads per step. At most
`max_ids` ids are followed, in the order their first sample came; samples of any other id are
dropped and counted (`too_many_ids`), so a flood of made-up ids cannot grow memory.
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import zenoh

from companion.flight.rss_phones import PhoneReadings
from sar_common.drops import DropReport, DropTally, ParseBudget
from sar_common.zenoh import PayloadError, RssSample

__all__ = ["RssInput", "RssReading", "RssSilent", "mean_dbm"]

MAX_IDS = 32
"""Transmitter ids followed at most (`companion.search.multi.MAX_PHONES`)."""
PARSE_PER_S = 4000
"""Samples parsed a second at most: a receiver sends one per phone and pose (tens of poses a
second, up to `MAX_IDS` phones; `companion sil --speed 40` with three phones sent bursts of
over 1000 a second)."""
MAX_SEQ_JUMP = 1000
"""A source's sequence number may skip this many ahead (lost samples); more is refused."""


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
                 logger: logging.Logger, report_s: float = 1.0, restart_s: float = 1.0,
                 parse_per_s: int = PARSE_PER_S, max_ids: int = MAX_IDS) -> None:
        """`report_s`: drops are logged and reported at most this often (wall s); `restart_s`:
        a source silent this long may start its sequence numbers again (a restarted receiver);
        `parse_per_s`: samples parsed a second at most, the rest dropped unread (`flood`;
        `PARSE_PER_S`); `max_ids`: transmitter ids followed at most.
        """
        self.key = key
        self._session = session
        self._loop = loop
        self._log = logger
        self._subscriber: Any = None
        self._waiters: list[tuple[float, asyncio.Future[RssReading]]] = []
        self.latest: RssReading | None = None
        self._recent: collections.deque[RssReading] = collections.deque(maxlen=256)
        self.received = 0
        self.drops = DropTally()
        self.on_dropped: Callable[[DropReport], None] | None = None
        """Called on the event loop with each period's drops (at most once per `report_s`)."""
        self.horizon: Callable[[], float | None] | None = None
        """The latest sample time `t` a reading may carry now (None: no bound); later ones are
        from the future and refused. Called on Zenoh's threads."""
        self._budget = ParseBudget(parse_per_s)
        self._report_s = report_s
        self._restart_s = restart_s
        self._tick: asyncio.TimerHandle | None = None
        self._seq_lock = threading.Lock()
        self._last_seq: dict[tuple[str, object], tuple[int, float]] = {}
        self.max_ids = max_ids
        self._followed: set[str] = set()
        self.phones = PhoneReadings()
        """Per transmitter id, the current step's readings (tagged samples only)."""

    @property
    def dropped(self) -> int:
        """Samples refused so far, for any reason."""
        return self.drops.total

    def start(self) -> None:
        self._subscriber = self._session.declare_subscriber(self.key, self._on_sample)
        self._tick = self._loop.call_later(self._report_s, self._report_tick)

    def close(self) -> None:
        if self._subscriber is not None:
            self._subscriber.undeclare()
            self._subscriber = None
        if self._tick is not None:
            self._tick.cancel()
            self._tick = None
            self.report_drops()

    def report_drops(self) -> DropReport | None:
        """Log and hand on the drops since the last report (on the event loop)."""
        report = self.drops.take()
        if report is not None:
            self._log.warning("%s", report.line())
            if self.on_dropped is not None:
                self.on_dropped(report)
        return report

    def _report_tick(self) -> None:
        self.report_drops()
        self._tick = self._loop.call_later(self._report_s, self._report_tick)

    # -- Zenoh's thread ----------------------------------------------------------------------

    def _on_sample(self, sample: zenoh.Sample) -> None:
        now = time.monotonic()
        if not self._budget.take(now):
            self.drops.add("flood", f"over {self._budget.per_s} samples a second, unread")
            return
        key = str(sample.key_expr)
        try:
            parsed = RssSample.from_json(sample.payload.to_bytes(), key=key)
        except PayloadError as exc:
            self.drops.add(exc.reason, str(exc))
            return
        horizon = None if self.horizon is None else self.horizon()
        if horizon is not None and parsed.t > horizon:
            self.drops.add("future", f"{key}: t = {parsed.t:.3f} s is later than "
                                     f"{horizon:.3f} s, the autopilot's clock and tolerance")
            return
        if parsed.tx_id is not None and not self._follow(parsed.tx_id):
            self.drops.add("too_many_ids", f"{key}: tx_id {parsed.tx_id!r}: already "
                                           f"following {self.max_ids} ids")
            return
        out_of_order = self._sequence(key, parsed.tx_id, parsed.seq, now)
        if out_of_order:
            self.drops.add("out_of_order", out_of_order)
            return
        with contextlib.suppress(RuntimeError):  # a closed loop: the flight is over
            self._loop.call_soon_threadsafe(self._deliver, RssReading(parsed, now))

    def _follow(self, tx_id: str) -> bool:
        """Whether samples of `tx_id` are read: an id followed, or a new one while fewer than
        `max_ids` are."""
        with self._seq_lock:
            if tx_id in self._followed:
                return True
            if len(self._followed) >= self.max_ids:
                return False
            self._followed.add(tx_id)
            return True

    def _sequence(self, key: str, tx_id: object, seq: int, now: float) -> str:
        """'' if `seq` goes forward for its source (by at most `MAX_SEQ_JUMP`, or after the
        source was silent `restart_s`), else the problem."""
        source = (key, tx_id)
        with self._seq_lock:
            last = self._last_seq.get(source)
            if (last is None or 0 < seq - last[0] <= MAX_SEQ_JUMP
                    or now - last[1] >= self._restart_s):
                self._last_seq[source] = (seq, now)
                return ""
        return f"{key}: seq {seq} does not follow {last[0]} (at most {MAX_SEQ_JUMP} ahead)"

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
        if reading.sample.tx_id is not None:
            self.phones.add(reading.sample.tx_id, reading.sample.rss_dbm, reading.sample.t)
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

    async def settle(self, last: RssReading, grace_s: float) -> None:
        """Wait (at most `grace_s`) until every id followed has a sample taken at or after
        `last`'s time: the rest of the pose's batch (a receiver sends one sample per phone and
        pose, back to back), so that a step is not cut between two phones of one pose."""
        loop = self._loop
        deadline = loop.time() + grace_s
        mark = last.received_mono
        while not self.phones.complete(last.sample.t):
            left = deadline - loop.time()
            if left <= 0:
                return
            try:
                mark = (await self.next_after(mark, left)).received_mono
            except RssSilent:
                return
