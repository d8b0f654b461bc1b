"""The supervisor: runs the search under watch and handles what interrupts it.

Each round runs three tasks in one `asyncio.TaskGroup`: the search, the next operator command
(`sar/<uav>/cmd`) and the link watchdog (no autopilot heartbeat for `link_timeout_s`). The
first to finish ends the round and the others are cancelled; an error in any of them ends the
round at once. Then:

- the search finished: that is the flight's result;
- the search is already finishing (landing, returning, hovering): it is not interrupted; a
  command goes back to the queue for the hover to read, and a lost link shows as a landing that
  does not finish;
- an operator command (`abort`: land where it is, `land`, `rtl`): the search is stopped and the
  flight ends as the operator said;
- the link lost: stop putting setpoints on the wire and wait for the link to come back; back
  within `link_resume_s`: resume (re-arming and taking off again if the autopilot restarted on
  the ground) with a new round; later: give the search up and land when it can;
- someone else disarmed the vehicle or changed its mode (`intervention.py`): the search ends
  under that failsafe's name (`disarmed_by_other`, `mode_changed`); the flight then secures the
  vehicle (runner.py);
- the charge left only just covers the way home (`battery_return.py`): the search is stopped,
  the drone flies home along the known moves and lands (`returned_low_battery`).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from typing import Literal, Protocol

from companion.flight.battery_return import BatteryReturn, ReturnCall
from companion.flight.finishers import Finishers
from companion.flight.intervention import OutsideIntervention
from companion.flight.link import Link
from companion.flight.mqtt import Command
from companion.flight.options import FlightOptions
from companion.flight.pilot import Pilot
from companion.flight.recorder import FlightRecorder
from companion.flight.result import FlightResult, Tally
from companion.flight.rss_failsafe import RssFailsafe

__all__ = ["RestartableSearch", "Supervisor"]


class RestartableSearch(Protocol):
    """A search that can be cancelled between two awaits and run again from where the drone is
    (`SearchLoop`)."""

    async def run(self) -> FlightResult: ...


_RECANCEL_S = 0.05
"""How soon a search that went on after being cancelled is cancelled again."""

_Interrupt = (tuple[Literal["operator"], Command] | tuple[Literal["link_lost"], None]
              | tuple[Literal["intervention"], OutsideIntervention]
              | tuple[Literal["battery"], ReturnCall])


class Supervisor:
    """Runs the search of one flight to its end, through operator commands and link losses."""

    def __init__(self, *, search: RestartableSearch, link: Link, pilot: Pilot, rss: RssFailsafe,
                 finishers: Finishers, recorder: FlightRecorder, tally: Tally,
                 commands: asyncio.Queue[Command], options: FlightOptions,
                 logger: logging.Logger, battery: BatteryReturn | None = None) -> None:
        self._search = search
        self._battery = battery
        self._link = link
        self._pilot = pilot
        self._rss = rss
        self._finishers = finishers
        self._recorder = recorder
        self._tally = tally
        self._commands = commands
        self._opt = options
        self._log = logger

    async def run(self) -> FlightResult:
        """Search, round after round, until the flight has a result."""
        while True:
            outcome = await self._round()
            if isinstance(outcome, FlightResult):
                return outcome
            if outcome[0] == "operator":
                return await self._operator(outcome[1])
            if outcome[0] == "intervention":
                return self._intervention(outcome[1])
            if outcome[0] == "battery" and self._battery is not None:
                return await self._battery.fly_home(outcome[1])
            result = await self._link_lost()
            if result is not None:
                return result

    async def _round(self) -> FlightResult | _Interrupt:
        """One run of the search under watch: its result, or what interrupted it."""
        try:
            async with asyncio.TaskGroup() as tg:
                search = tg.create_task(self._search.run(), name="search")
                command = tg.create_task(self._commands.get(), name="command")
                watchdog = tg.create_task(self._link_watchdog(), name="link-watchdog")
                outside = tg.create_task(self._intervention_watchdog(), name="intervention")
                battery = tg.create_task(self._battery_watchdog(), name="battery")
                done, _ = await asyncio.wait({search, command, watchdog, outside, battery},
                                             return_when=asyncio.FIRST_COMPLETED)
                for task in (command, watchdog, outside, battery):
                    if not task.done():
                        task.cancel()
                interrupted = search not in done and not self._finishers.finishing
                if interrupted:
                    await _stop(search)
                elif search not in done and command in done:
                    self._commands.put_nowait(command.result())
        except BaseExceptionGroup as group:
            # Only the search can fail (the watchers wait, nothing more): raise its error,
            # unless it is someone else flying the vehicle, which the pilot noticed first.
            if len(group.exceptions) == 1:
                exc = group.exceptions[0]
                if isinstance(exc, OutsideIntervention):
                    return ("intervention", exc)
                raise exc from None
            raise
        if not interrupted:
            return search.result()
        if command.done() and not command.cancelled():
            return ("operator", command.result())
        if outside.done() and not outside.cancelled():
            return ("intervention", outside.result())
        if battery.done() and not battery.cancelled():
            return ("battery", battery.result())
        return ("link_lost", None)

    async def _battery_watchdog(self) -> ReturnCall:
        """Returns when the low-battery return is due (never without a `BatteryReturn`)."""
        if self._battery is not None and self._opt.battery_reserve_pct > 0:
            return await self._battery.due()
        while True:
            await asyncio.sleep(3600.0)

    async def _intervention_watchdog(self) -> OutsideIntervention:
        """Returns when the heartbeat shows a disarm or a mode the companion did not ask for
        (while no finisher has begun: a landing changes the mode on purpose)."""
        watch = self._pilot.watch
        while True:
            found = watch.check()
            if found is not None and not self._finishers.finishing:
                return found
            await asyncio.sleep(0.05)

    def _intervention(self, exc: OutsideIntervention) -> FlightResult:
        """Someone else flies the vehicle now: the search ends under the failsafe's name."""
        self._pilot.watch.stop()
        self._finishers.begin()
        self._log.error("%s: %s; the search ends", exc.reason, exc.detail)
        self._tally.failsafes.append(exc.reason)
        self._recorder.event("failsafe", reason=exc.reason, action="end_search",
                             detail=exc.detail, steps=self._tally.progress.steps)
        self._recorder.set_state("failsafe")
        what = "disarmed" if exc.reason == "disarmed_by_other" else "mode changed"
        return self._tally.result("aborted", f"{what} by someone else ({exc.detail})")

    async def _link_watchdog(self) -> None:
        """Returns when no heartbeat has come for `link_timeout_s` (wall clock)."""
        while self._link.heartbeat_age_s() < self._opt.link_timeout_s:
            await asyncio.sleep(0.1)

    async def _operator(self, cmd: Command) -> FlightResult:
        self._log.warning("operator %s: ending the search", cmd)
        self._recorder.event("operator", command=cmd, steps=self._tally.progress.steps)
        if cmd == "rtl":
            await self._finishers.rtl()
            return self._tally.result("aborted", "operator rtl")
        await self._finishers.land()
        return self._tally.result("aborted", f"operator {cmd}")

    async def _link_lost(self) -> FlightResult | None:
        """Wait for the link; None: it is back and the search resumes."""
        o, link, rec = self._opt, self._link, self._recorder
        link.pause_setpoints(True)
        self._pilot.watch.stop()  # the heartbeat is what is missing
        held_before = link.wire.dropped_setpoints
        self._tally.failsafes.append("link_lost")
        self._log.error("autopilot link lost (no heartbeat for %.1f s): setpoints stopped, "
                        "waiting up to %.0f s for it to come back", o.link_timeout_s,
                        o.link_resume_s)
        rec.event("failsafe", reason="link_lost", action="stop_setpoints",
                  steps=self._tally.progress.steps)
        rec.set_state("failsafe")
        try:
            await link.wire.wait_for(lambda: link.heartbeat_age_s() < 1.0, o.link_resume_s,
                                     "the autopilot link")
        except TimeoutError:
            self._log.error("the link did not come back within %.0f s: search given up",
                            o.link_resume_s)
            rec.event("failsafe", reason="link_not_restored", action="land_when_back")
            with contextlib.suppress(TimeoutError):
                await link.wire.wait_for(lambda: link.heartbeat_age_s() < 1.0,
                                         o.land_timeout_s, "the autopilot link")
                link.pause_setpoints(False)
                await self._finishers.land()
            return self._tally.result("failed", "autopilot link lost")
        restarted = not link.state.armed
        self._rss.forget_clock()  # a restarted autopilot's clock starts again
        self._log.warning("autopilot link back (%s); resuming the search",
                          "vehicle restarted on the ground" if restarted else "still flying")
        link.pause_setpoints(False)
        held = link.wire.dropped_setpoints - held_before
        self._log.info("%d setpoint(s) held back while the link was down", held)
        if restarted:
            await self._pilot.take_off()
        elif not link.position_control_active():
            await self._pilot.start_position_control()
        else:
            self._pilot.watch.expect_position_control()
        rec.event("failsafe", reason="link_restored", action="resume", restarted=restarted,
                  setpoints_held=held, steps=self._tally.progress.steps)
        rec.set_state("searching")
        return None


async def _stop(task: asyncio.Task[FlightResult]) -> None:
    """Cancel `task` and wait until it has ended, cancelling again if it went on.

    In Python 3.11 `asyncio.wait_for` swallows a cancellation that arrives just as what it
    waits for completes (fixed in 3.12); the search waits that way on every position update,
    so one `cancel()` can be lost and the search would fly on past an operator's abort.
    """
    while not task.done():
        task.cancel()
        await asyncio.wait({task}, timeout=_RECANCEL_S)
