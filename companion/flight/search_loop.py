"""The search loop: a fresh reading, a decision, one grid move; again until a decision stops it.

It can be cancelled between any two awaits and started again from wherever the drone is: what
it has done lives in the `Tally`, so a supervisor may interrupt it (operator, lost link) and
resume it. The decision itself is the pure `DecisionStep` it is given (`next_decision` by
default): this loop only flies what it decides and records what happened.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Awaitable, Callable
from typing import Any

import numpy as np

from companion.flight.finishers import Finishers
from companion.flight.link import Link, LinkError
from companion.flight.options import FlightOptions
from companion.flight.pilot import Pilot
from companion.flight.recorder import FlightRecorder
from companion.flight.result import FlightResult, SearchEnded, Tally
from companion.flight.rss import RssReading
from companion.flight.rss_failsafe import RssFailsafe
from companion.flight.search import (
    Decision,
    LoopDetector,
    SearchLimits,
    SearchProgress,
    next_decision,
)
from companion.policy import Observation, Policy

__all__ = ["DecisionStep", "SearchLoop", "recentre", "run_loop"]

DecisionStep = Callable[
    [Policy, Observation, float | None, SearchProgress, SearchLimits, np.random.Generator],
    Decision]
"""What to do next from (policy, observation, fresh reading dBm, progress, limits, rng)."""

_FAILED = {"budget": "step budget spent",
           "loop": "the policy loops (a cell revisited with no random move since)"}


async def run_loop(rss: RssFailsafe, start: Callable[[], Awaitable[None]],
                   step: Callable[[float | None, RssReading], Awaitable[FlightResult | None]]
                   ) -> FlightResult:
    """The loop both searches share: `start`, then a fresh reading and a `step` until a step
    returns the flight's result (or a part of the flight ends it with `SearchEnded`)."""
    try:
        await start()
        mark = time.monotonic()
        while True:
            rss_dbm, last = await rss.fresh(mark)
            result = await step(rss_dbm, last)
            if result is not None:
                return result
            mark = time.monotonic()
    except SearchEnded as ended:
        return ended.result


async def recentre(pilot: Pilot, options: FlightOptions) -> None:
    """Resuming (or starting) between cells: go to the nearest cell centre first."""
    n, e = pilot.nearest_centre_ned()
    if pilot.horizontal_error(n, e) > options.arrival_tol_m:
        await pilot.fly_to(n, e, pilot.yaw_now(), purpose="recentre")


class SearchLoop:
    """The search of one flight, restartable; `run()` returns when the flight is over."""

    def __init__(self, *, policy: Policy, link: Link, pilot: Pilot, rss: RssFailsafe,
                 finishers: Finishers, recorder: FlightRecorder, tally: Tally,
                 options: FlightOptions, logger: logging.Logger, rng: np.random.Generator,
                 decide: DecisionStep = next_decision) -> None:
        self._policy = policy
        self._link = link
        self._pilot = pilot
        self._rss = rss
        self._finishers = finishers
        self._recorder = recorder
        self._tally = tally
        self._opt = options
        self._log = logger
        self._rng = rng
        self._decide = decide
        self.limits = SearchLimits(policy.meta.threshold_dbm, options.max_steps)
        policy.encoder.reset()  # a new search: an encoder's history starts here
        self._loops = LoopDetector()

    async def run(self) -> FlightResult:
        """Search from where the drone is until found, given up, or ended by a failsafe."""
        return await run_loop(self._rss, self._start, self._step)

    async def _start(self) -> None:
        await recentre(self._pilot, self._opt)
        pilot = self._pilot
        p0 = self._link.position
        if p0 is not None:
            # A (re)start: the drone may have been moved (an autopilot restart puts it back at
            # the take-off point), which is no loop of the policy's; and the arrival time of a
            # previous autopilot's clock means nothing now.
            self._loops = LoopDetector()
            here = self._policy.grid.cell_at_ned(p0.north_m, p0.east_m)
            self._loops.start(here)
            self._tally.at(self._policy.grid.center_plan(here))
            pilot.arrival_boot_s = p0.boot_s

    async def _step(self, rss_dbm: float | None, last: RssReading) -> FlightResult | None:
        """Decide on a fresh reading and fly the move; a result when the search is over."""
        o, grid, tally = self._opt, self._policy.grid, self._tally
        p = self._link.position
        if p is None:
            raise LinkError("telemetry", "no position")
        obs = Observation(p.north_m, p.east_m, rss_dbm, self._link.state.yaw_deg)
        t_dec = time.perf_counter()
        d = self._decide(self._policy, obs, rss_dbm, tally.progress, self.limits, self._rng)
        decide_ms = (time.perf_counter() - t_dec) * 1e3
        tally.decide_ms.append(decide_ms)
        if d.kind != "move":
            return await self._conclude(d)
        await self._link.move_to(d.north_m, d.east_m, -o.altitude_m, d.yaw_deg)
        cell = grid.cell(d.cell)
        step: dict[str, Any] = {
            "step": tally.progress.steps + 1, "cell": list(cell),
            "xy": _xy(grid.center_plan(d.cell)), "action": d.action_name,
            "target_xy": _xy(grid.center_plan(d.target_cell)),
            "random": d.random, "rss_dbm": None if rss_dbm is None else round(rss_dbm, 3),
            "rss_seq": last.sample.seq, "rss_t": last.sample.t,
            "target_ned": [d.north_m, d.east_m], "decide_ms": round(decide_ms, 4)}
        verdict = await self._pilot.fly_to(d.north_m, d.east_m, d.yaw_deg, purpose="step",
                                           sent=True)
        # The setpoint's first time on the wire is known once it has left (MAVSDK sends
        # from its own thread): sample arrival -> setpoint on the wire.
        wire = self._link.wire_mono
        latency = None if wire is None else (wire - last.received_mono) * 1e3
        if latency is not None:
            tally.latencies_ms.append(latency)
        step["latency_ms"] = None if latency is None else round(latency, 4)
        if verdict == "arrived":
            tally.progress = tally.progress.arrived(d.action, grid.spacing_m)
            tally.cells.append(grid.cell(d.target_cell))
            tally.at(grid.center_plan(d.target_cell))
            looped = self._loops.arrive(d.target_cell)
            self._recorder.record("step", **step, outcome="arrived",
                                  path_m=round(tally.progress.path_m, 3))
            self._recorder.report_status()
            if looped:
                # The cell policy is deterministic: the same cells again, for ever.
                return await self._conclude(Decision("loop", d.target_cell, rss_dbm))
            return None
        tally.progress = tally.progress.blocked(d.action)
        self._loops.random_move()
        fix = self._recorder.fix()
        stopped_at = None if fix is None else fix.xy_list()
        self._recorder.record("step", **step, outcome="wall_blocked", stopped_at=stopped_at)
        self._recorder.event("wall_blocked", action=d.action_name, cell=list(cell),
                             xy=step["xy"], stopped_at=stopped_at, steps=tally.progress.steps)
        cn, ce = grid.center_ned(d.cell)
        back = await self._pilot.fly_to(cn, ce, d.yaw_deg, purpose="back")
        if back != "arrived":
            raise LinkError("search", "could not return to the cell after a wall block")
        return None

    async def _conclude(self, d: Decision) -> FlightResult:
        """Found: report, then the mission's `on_found`; otherwise report the failure, land."""
        rec, tally = self._recorder, self._tally
        progress = tally.progress
        fix = rec.fix()
        if d.kind == "found":
            self._finishers.begin()
            rec.set_state("found")
            xy = fix.xy if fix is not None else (math.nan, math.nan)
            self._log.warning("victim found: RSS %.2f dBm >= %.2f dBm at (%.2f, %.2f) after %d "
                              "steps, %.1f m", d.rss_dbm, self.limits.threshold_dbm, *xy,
                              progress.steps, progress.path_m)
            sim = tally.search_sim_s()
            grid = self._policy.grid
            rec.event("victim_found", position=None if fix is None else fix.xy_json(),
                      cell=list(grid.cell(d.cell)), xy=_xy(grid.center_plan(d.cell)),
                      rss_dbm=None if d.rss_dbm is None else round(d.rss_dbm, 3),
                      threshold_dbm=round(self.limits.threshold_dbm, 3),
                      steps=progress.steps, path_m=round(progress.path_m, 3),
                      wall_blocks=progress.wall_blocks,
                      time_s=round(tally.search_wall_s(), 3),
                      sim_time_s=None if sim is None else round(sim, 3))
            await self._finishers.after_found()
            return tally.result("found", "RSS at or above the found threshold",
                                None if fix is None else fix.xy, d.rss_dbm)
        reason = _FAILED.get(d.kind, "every move refused here")
        self._log.error("search ended without the victim at (%.2f, %.2f): %s",
                        *self._policy.grid.center_plan(d.cell), reason)
        rec.event("search_failed", reason=reason, steps=progress.steps,
                  path_m=round(progress.path_m, 3))
        await self._finishers.land()
        return tally.result("not_found", reason, None, d.rss_dbm)


def _xy(xy: tuple[float, float]) -> list[float]:
    """Plan (x, y) metres for a record, to the millimetre."""
    return [round(xy[0], 3), round(xy[1], 3)]
