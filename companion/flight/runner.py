"""The flight: connect, take off, search by RSS, report, finish; with the failsafes.

`Flight.run()` owns everything for one flight in one event loop: the MAVLink link, the Zenoh
RSS input, the MQTT reporter and the flight log. It is put together from one part per concern:

- `FlightRecorder` (recorder.py): the flight log, status, events and telemetry to the ground;
- `Pilot` (pilot.py): take-off, position control, one setpoint at a time, judged by the motion;
- `SearchLoop` (search_loop.py): reading, decision, move, for any `companion.search.Searcher`
  (a cell policy is one: `companion.search.cell.CellPolicySearcher`);
- `RssFailsafe` (rss_failsafe.py): fresh readings; hold, resume or land when they stop;
- `Supervisor` (supervisor.py): the search under watch of operator commands and the link;
- `Finishers` (finishers.py): land, return to launch, hover;
- `BatteryReturn` (battery_return.py): home along the known moves while the charge still
  covers the way;
- `Tally` and `FlightResult` (result.py): the figures and how the flight ended.

All durations are wall-clock seconds (the autopilot may run its physics faster).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import time
from pathlib import Path

import numpy as np

from companion.flight.battery_return import BatteryReturn
from companion.flight.finishers import Finishers
from companion.flight.home_route import HomeRoute
from companion.flight.link import Link, LinkError
from companion.flight.mission_file import FlightMission
from companion.flight.mqtt import Reporter
from companion.flight.options import FlightOptions
from companion.flight.pilot import Pilot
from companion.flight.recorder import FlightRecorder
from companion.flight.result import FlightResult, Outcome, Tally
from companion.flight.rss import RssInput
from companion.flight.rss_failsafe import RssFailsafe
from companion.flight.search_loop import SearchLoop
from companion.flight.supervisor import Supervisor
from companion.policy import GridMeta
from companion.search.api import Searcher

__all__ = ["Flight", "FlightOptions", "FlightResult", "Outcome"]


class Flight:
    """One flight of a searcher over a link, with RSS from Zenoh and reports to MQTT.

    `searcher` (a cell policy is one: `companion.search.cell.CellPolicySearcher`) navigates
    `grid`; `threshold_dbm` is only reported (the searcher decides when it has found the
    victim). `rng` is the searcher's (default: seeded with `options.seed`). `home_moves`
    (`[S, 8]`, -1 where a move is not allowed) is the plan's move table the way home is found
    on; None: the moves this flight flies, learnt as it goes (a cell policy has no plan).
    """

    def __init__(self, *, link: Link, rss: RssInput, reporter: Reporter,
                 options: FlightOptions, logger: logging.Logger, searcher: Searcher,
                 grid: GridMeta, threshold_dbm: float = math.nan,
                 log_path: Path | None = None, mission: FlightMission | None = None,
                 rng: np.random.Generator | None = None,
                 home_moves: np.ndarray | None = None) -> None:
        self.searcher = searcher
        self.grid = grid
        self.link = link
        self.rss = rss
        self.reporter = reporter
        self.opt = options
        self.log = logger
        self.mission = mission
        self.signalled = False
        self.tally = Tally(threshold_dbm=threshold_dbm)
        self.recorder = FlightRecorder(reporter=reporter, link=link, grid=grid,
                                       tally=self.tally, log_path=log_path, logger=logger,
                                       near_m=2.0 if mission is None else
                                       mission.found_radius_m)
        self.pilot = Pilot(link=link, grid=grid, options=options, recorder=self.recorder,
                           logger=logger)
        self.finishers = Finishers(link=link, recorder=self.recorder,
                                   commands=reporter.commands, options=options, logger=logger,
                                   watch=self.pilot.watch)
        self.rss_failsafe = RssFailsafe(rss=rss, pilot=self.pilot, finishers=self.finishers,
                                        recorder=self.recorder, tally=self.tally,
                                        options=options, logger=logger, link=link)
        home = grid.state(*grid.cell_of_plan(grid.takeoff_x, grid.takeoff_y))
        route = HomeRoute.learnt(grid.n_states, home, grid.spacing_m) if home_moves is None \
            else HomeRoute(home_moves, home, grid.spacing_m)
        route.distance_m(home)  # the plan's shortest paths, computed now rather than in flight
        self.battery = BatteryReturn(link=link, pilot=self.pilot, finishers=self.finishers,
                                     recorder=self.recorder, tally=self.tally, grid=grid,
                                     route=route, options=options, logger=logger,
                                     learn=home_moves is None)
        rng = np.random.default_rng(options.seed) if rng is None else rng
        self.search = SearchLoop(
            searcher=searcher, grid=grid, link=link, pilot=self.pilot,
            rss=self.rss_failsafe, finishers=self.finishers, recorder=self.recorder,
            tally=self.tally, options=options, logger=logger, rng=rng,
            found_radius_m=None if mission is None else mission.found_radius_m)
        self.tally.tx_ids = rss.phones.heard  # the ids heard, as the input learns them
        self.supervisor = Supervisor(
            search=self.search, link=link, pilot=self.pilot, rss=self.rss_failsafe,
            finishers=self.finishers, recorder=self.recorder, tally=self.tally,
            commands=reporter.commands, options=options, logger=logger, battery=self.battery)
        rss.on_dropped = lambda drops: self.recorder.record("rss_dropped", **drops.record())

    @property
    def state_name(self) -> str:
        """The flight's state as last reported (`connecting`, `armed`, `searching`, ...)."""
        return self.recorder.state

    @property
    def trace_xy(self) -> list[tuple[float, float]]:
        """Every position seen while moving, plan frame metres."""
        return self.pilot.trace_xy

    async def run(self) -> FlightResult:
        """Fly to the end, whatever happens: the result says how it went. However it ended,
        the vehicle is left landed and disarmed while its autopilot still answers
        (`FlightResult.vehicle_secured`)."""
        telemetry = asyncio.create_task(self.recorder.telemetry(), name="telemetry")
        try:
            result = await self._run_guarded()
            result.vehicle_secured = await self._secure(result)
        finally:
            telemetry.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await telemetry
        result.flight_wall_s = self.recorder.elapsed_s
        result.battery = self.battery.summary()
        if not await self.reporter.flush(self.opt.mqtt_flush_s):
            self.log.warning("MQTT: %d event(s) not delivered (broker unreachable); they are "
                             "in the flight log", self.reporter.pending_events)
        result.events_undelivered = self.reporter.pending_events
        self.rss.report_drops()  # the last period's, into the flight log before its end
        result.rss_dropped = self.rss.dropped
        result.rss_dropped_reasons = dict(self.rss.drops.by_reason)
        result.commands_dropped = self.reporter.dropped_commands
        result.commands_ignored = dict(self.reporter.ignored_commands)
        result.telemetry_refused = dict(self.link.wire.gate.refused)
        log_path = self.recorder.log_path
        result.flight_log = None if log_path is None else str(log_path)
        mcap_path = self.recorder.mcap_path
        result.flight_mcap = None if mcap_path is None else str(mcap_path)
        tlog = self.link.wire.tlog_path
        result.tlog = None if tlog is None else str(tlog)
        self.recorder.record("end", **result.summary())
        self.recorder.close()
        return result

    async def _run_guarded(self) -> FlightResult:
        """The flight; a link error or a bug ends it as failed (the vehicle is secured after)."""
        try:
            return await self._run()
        except LinkError as exc:
            self.log.error("flight failed: %s", exc)
            self.recorder.event("failsafe", reason="link_error", step=exc.step,
                                detail=str(exc))
            return self.tally.result("failed", str(exc))
        except Exception as exc:  # a bug must not leave the vehicle flying without a plan
            self.log.exception("flight failed on an internal error")
            self.recorder.event("failsafe", reason="internal_error",
                                detail=f"{type(exc).__name__}: {exc}")
            return self.tally.result("failed", f"internal error: {type(exc).__name__}: {exc}")

    async def _secure(self, result: FlightResult) -> bool | None:
        """Land and disarm a vehicle the flight left armed; None: no autopilot was ever
        heard (nothing to secure)."""
        link, fin = self.link, self.finishers
        if link.state.heartbeat_mono is None:
            return None
        if not link.state.armed and link.heartbeat_age_s() < self.opt.link_timeout_s:
            return True
        commanded = fin.landed and link.on_ground()
        if not commanded:
            # The flight ended other than by a landing it commanded: a failure, a refusal.
            self.log.warning("the flight ended (%s: %s) with the vehicle armed: landing and "
                             "disarming it", result.outcome, result.reason)
            self.recorder.event("failsafe", reason="ended_armed", action="land_and_disarm",
                                outcome=result.outcome, detail=result.reason)
            result.failsafes.append("ended_armed")
        try:
            problem = await fin.secure()
        except Exception as exc:  # noqa: BLE001 - report it; the vehicle is what matters
            self.log.exception("securing the vehicle failed")
            problem = f"internal error: {type(exc).__name__}: {exc}"
        result.secure_attempts = fin.secure_attempts
        if problem is None:
            if self.recorder.state != "landed":
                self.recorder.set_state("landed")
            return True
        self.log.error("the vehicle could not be landed and disarmed: %s", problem)
        self.recorder.event("failsafe", reason="vehicle_not_secured", detail=problem)
        return False

    async def _run(self) -> FlightResult:
        self.recorder.set_state("connecting")
        await self.link.wait_vehicle(self.opt.connect_timeout_s)
        self.log.info("autopilot found: %s personality, backend %s",
                      self.link.state.personality, self.link.name)
        await self.pilot.take_off()
        self.tally.search_t0 = time.monotonic()
        self.recorder.set_state("searching")
        return await self.supervisor.run()
