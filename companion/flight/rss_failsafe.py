"""Fresh RSS readings for the search, and the RSS failsafe when the receiver falls silent.

After an arrival the search needs a reading taken after it. No fresh sample within
`rss_timeout_s`: hold position at the nearest cell centre and report it; samples back: resume;
still none `rss_land_s` after the hold began: land and end the flight (`SearchEnded`). When the
receiver stamps samples on the autopilot's clock, one stamped more than `rss_future_s` after
that clock now is refused by the input (`RssInput.horizon`). With several phones (samples
tagged with `tx_id`) a step's readings are per id (`phone_readings`).
"""

from __future__ import annotations

import logging
import math
import time

from companion.flight.finishers import Finishers
from companion.flight.link import Link
from companion.flight.options import FlightOptions
from companion.flight.pilot import Pilot
from companion.flight.recorder import FlightRecorder
from companion.flight.result import SearchEnded, Tally
from companion.flight.rss import RssInput, RssReading, RssSilent
from companion.flight.rss_clock import AutopilotClock
from companion.flight.rss_phones import Readings

__all__ = ["BATCH_GRACE_S", "RssFailsafe"]

BATCH_GRACE_S = 0.2
"""Wall seconds a step waits for the rest of a pose's samples (one per phone)."""


class RssFailsafe:
    """Readings from `RssInput` that are fresh after an arrival, with the hold-resume-land rule."""

    def __init__(self, *, rss: RssInput, pilot: Pilot, finishers: Finishers,
                 recorder: FlightRecorder, tally: Tally, options: FlightOptions,
                 logger: logging.Logger, link: Link | None = None) -> None:
        self._rss = rss
        self._pilot = pilot
        self._finishers = finishers
        self._recorder = recorder
        self._tally = tally
        self._opt = options
        self._log = logger
        self._clock_shared: bool | None = None
        self._clock = None if link is None else AutopilotClock(link)
        if self._clock is not None:
            rss.horizon = self.horizon

    def forget_clock(self) -> None:
        """The autopilot restarted: its clock starts again, decide anew if samples share it."""
        self._clock_shared = None
        if self._clock is not None:
            self._clock.forget()

    def horizon(self) -> float | None:
        """The latest time a sample may be stamped with now (autopilot s), None for no bound:
        the receiver is not (yet known to be) on the autopilot's clock. Any thread."""
        clock = self._clock
        now = None if clock is None or not self._clock_shared else clock.now_s()
        if clock is None or now is None:
            return None
        return now + self._opt.rss_future_s + clock.lag_s()

    async def fresh(self, mark: float) -> tuple[float | None, RssReading]:
        """The mean (dBm) of fresh readings that arrived after `mark` (monotonic s) and the last
        of them; on silence hold, wait, and land after `rss_land_s` (`SearchEnded`).

        A "no signal" reading (null on Zenoh, None here) is fresh like any other: the mean is
        None when no reading had a signal; it never triggers the silence failsafe."""
        o = self._opt
        rec = self._recorder
        steps = self._tally.progress.steps
        try:
            mean, readings = await self._rss.fresh(mark, o.samples_per_step, o.rss_timeout_s,
                                                   self._min_sample_t())
        except RssSilent as exc:
            self._tally.failsafes.append("rss_silent")
            hint = "" if exc.last_mono is not None else (
                f" (is a receiver publishing {self._rss.key} on matching --zenoh endpoints?)")
            self._log.error("RSS silent: %s%s; holding position", exc, hint)
            await self._pilot.hold()
            rec.event("failsafe", reason="rss_silent", action="hold", steps=steps)
            rec.set_state("failsafe")
            try:
                mean, readings = await self._rss.fresh(time.monotonic(), o.samples_per_step,
                                                       o.rss_land_s)
            except RssSilent:
                self._log.error("RSS still silent after %.0f s: landing", o.rss_land_s)
                rec.event("failsafe", reason="rss_lost", action="land", steps=steps)
                await self._finishers.land()
                raise SearchEnded(self._tally.result("failed", "RSS lost")) from None
            self._log.warning("RSS back; resuming the search")
            rec.event("failsafe", reason="rss_restored", action="resume", steps=steps)
            rec.set_state("searching")
        last = readings[-1]
        self._tally.reading(mean, last.sample.t)
        return mean, last

    def begin_step(self) -> None:
        """The search starts (or resumes) here: what the phones' current step heard before is
        forgotten."""
        self._rss.phones.begin()

    async def phone_readings(self, last: RssReading) -> Readings | None:
        """The step's reading per transmitter id, once the pose of `last` is complete (None:
        the stream has no ids, the step's reading is `fresh`'s). The step ran from the previous
        call: the move to this cell and the wait for a fresh sample here."""
        phones = self._rss.phones
        if not phones.tagged:
            return None
        await self._rss.settle(last, BATCH_GRACE_S)
        return phones.take()

    def _min_sample_t(self) -> float | None:
        """The arrival on the autopilot's clock, if the receiver stamps samples on that clock.

        The simulated receiver stamps each sample with the time of the pose it was computed
        at, which is the autopilot's time_boot_ms clock; a receiver with a clock of its own
        (more than 5 s apart) is only held to "arrived after the arrival" on our clock.
        """
        arrival = self._pilot.arrival_boot_s
        latest = self._rss.latest
        if arrival is None or not math.isfinite(arrival) or latest is None:
            return None
        if self._clock_shared is None:
            self._clock_shared = abs(latest.sample.t - arrival) < 5.0
            if not self._clock_shared:
                self._log.warning("RSS timestamps (t=%.1f) are not on the autopilot's clock "
                                  "(%.1f s): freshness by arrival time only",
                                  latest.sample.t, arrival)
        return arrival if self._clock_shared else None
