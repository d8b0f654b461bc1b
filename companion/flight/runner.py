"""The flight: connect, take off, search by RSS, report, finish; with the failsafes.

`Flight.run()` owns everything for one flight in one event loop: the MAVLink link, the Zenoh
RSS input, the MQTT reporter and the flight log. It is put together from one part per concern:

- `FlightRecorder` (recorder.py): the flight log, status, events and telemetry to the ground;
- `Pilot` (pilot.py): take-off, position control, one setpoint at a time, judged by the motion;
- `SearchLoop` (search_loop.py): reading, pure decision (`search.next_decision`), move; or
  `SearcherLoop` (searcher_loop.py): the same for any `companion.search.Searcher`;
- `RssFailsafe` (rss_failsafe.py): fresh readings; hold, resume or land when they stop;
- `Supervisor` (supervisor.py): the search under watch of operator commands and the link;
- `Finishers` (finishers.py): land, return to launch, hover;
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
from typing import TYPE_CHECKING

import numpy as np

from companion.flight.finishers import Finishers
from companion.flight.link import Link, LinkError
from companion.flight.mission_file import FlightMission
from companion.flight.mqtt import Reporter
from companion.flight.options import FlightOptions
from companion.flight.pilot import Pilot
from companion.flight.recorder import FlightRecorder
from companion.flight.result import FlightResult, Outcome, Tally
from companion.flight.rss import RssInput
from companion.flight.rss_failsafe import RssFailsafe
from companion.flight.search import next_decision
from companion.flight.search_loop import DecisionStep, SearchLoop
from companion.flight.supervisor import RestartableSearch, Supervisor
from companion.policy import GridMeta, Policy

if TYPE_CHECKING:
    from companion.search.api import Searcher

__all__ = ["Flight", "FlightOptions", "FlightResult", "Outcome"]


class Flight:
    """One flight of a cell policy or a searcher over a link, with RSS from Zenoh and reports
    to MQTT.

    Give either `policy` (a cell policy, flown by `SearchLoop` with the decision step `decide`,
    default `next_decision`) or `searcher` with the `grid` it navigates (flown by
    `SearcherLoop`; `threshold_dbm` is only reported). `rng` draws the cell policy's
    replacement of a move a wall stopped, or is the searcher's (default: seeded with
    `options.seed`).
    """

    def __init__(self, *, link: Link, rss: RssInput, reporter: Reporter,
                 options: FlightOptions, logger: logging.Logger, policy: Policy | None = None,
                 searcher: Searcher | None = None, grid: GridMeta | None = None,
                 threshold_dbm: float = math.nan, log_path: Path | None = None,
                 mission: FlightMission | None = None, rng: np.random.Generator | None = None,
                 decide: DecisionStep = next_decision) -> None:
        if (policy is None) == (searcher is None):
            raise ValueError("a flight flies either a policy or a searcher, not both or none")
        if searcher is not None and grid is None:
            raise ValueError("a searcher's flight needs the grid it navigates")
        if policy is not None:
            if grid is not None and grid.differences(policy.grid):
                raise ValueError("grid: the policy's grid differs: "
                                 + "; ".join(grid.differences(policy.grid)))
            grid = policy.grid
            threshold_dbm = policy.meta.threshold_dbm
        assert grid is not None  # noqa: S101 - for mypy: set on both branches above
        self.policy = policy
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
                                       tally=self.tally, log_path=log_path)
        self.pilot = Pilot(link=link, grid=grid, options=options, recorder=self.recorder,
                           logger=logger)
        self.finishers = Finishers(link=link, recorder=self.recorder,
                                   commands=reporter.commands, options=options, logger=logger)
        self.rss_failsafe = RssFailsafe(rss=rss, pilot=self.pilot, finishers=self.finishers,
                                        recorder=self.recorder, tally=self.tally,
                                        options=options, logger=logger, link=link)
        rng = np.random.default_rng(options.seed) if rng is None else rng
        self.search: RestartableSearch
        if policy is not None:
            self.search = SearchLoop(
                policy=policy, link=link, pilot=self.pilot, rss=self.rss_failsafe,
                finishers=self.finishers, recorder=self.recorder, tally=self.tally,
                options=options, logger=logger, rng=rng, decide=decide)
        else:
            assert searcher is not None  # noqa: S101 - for mypy: checked above
            from companion.flight.searcher_loop import SearcherLoop  # only a searcher needs it

            self.search = SearcherLoop(
                searcher=searcher, grid=grid, link=link, pilot=self.pilot,
                rss=self.rss_failsafe, finishers=self.finishers, recorder=self.recorder,
                tally=self.tally, options=options, logger=logger, rng=rng)
        self.supervisor = Supervisor(
            search=self.search, link=link, pilot=self.pilot, rss=self.rss_failsafe,
            finishers=self.finishers, recorder=self.recorder, tally=self.tally,
            commands=reporter.commands, options=options, logger=logger)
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
        telemetry = asyncio.create_task(self.recorder.telemetry(), name="telemetry")
        try:
            result = await self._run()
        except LinkError as exc:
            self.log.error("flight failed: %s", exc)
            self.recorder.event("failsafe", reason="link_error", detail=str(exc))
            result = self.tally.result("failed", str(exc))
        except Exception as exc:  # a bug must not leave the vehicle flying without a plan
            self.log.exception("flight failed on an internal error; landing")
            self.recorder.event("failsafe", reason="internal_error", action="land",
                                detail=f"{type(exc).__name__}: {exc}")
            with contextlib.suppress(Exception):
                await asyncio.wait_for(self.link.land(), 5.0)
            result = self.tally.result("failed",
                                       f"internal error: {type(exc).__name__}: {exc}")
        finally:
            telemetry.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await telemetry
        result.flight_wall_s = self.recorder.elapsed_s
        if not await self.reporter.flush(self.opt.mqtt_flush_s):
            self.log.warning("MQTT: %d event(s) not delivered (broker unreachable); they are "
                             "in the flight log", self.reporter.pending_events)
        result.events_undelivered = self.reporter.pending_events
        self.rss.report_drops()  # the last period's, into the flight log before its end
        result.rss_dropped = self.rss.dropped
        result.rss_dropped_reasons = dict(self.rss.drops.by_reason)
        result.commands_dropped = self.reporter.dropped_commands
        log_path = self.recorder.log_path
        result.flight_log = None if log_path is None else str(log_path)
        tlog = self.link.wire.tlog_path
        result.tlog = None if tlog is None else str(tlog)
        self.recorder.record("end", **result.summary())
        self.recorder.close()
        return result

    async def _run(self) -> FlightResult:
        self.recorder.set_state("connecting")
        await self.link.wait_vehicle(self.opt.connect_timeout_s)
        self.log.info("autopilot found: %s personality, backend %s",
                      self.link.state.personality, self.link.name)
        await self.pilot.take_off()
        self.tally.search_t0 = time.monotonic()
        self.recorder.set_state("searching")
        return await self.supervisor.run()
