"""The search loop: the flight of any `companion.search.Searcher`, the cell policy included.

One loop flies every searcher: the paper's cell policy (`companion.search.cell.
CellPolicySearcher`) and the searchers for a victim nobody knows alike. It is made of the
flight's parts (`Pilot`, `RssFailsafe`, `Finishers`, `FlightRecorder`, `Tally`); the
`Supervisor` may cancel it between any two awaits (operator, lost link) and start it again from
wherever the drone is: what it has done lives in the `Tally`. At its first start it resets the
searcher at the drone's cell and heading; then, per arrival: a fresh reading (None, "no
signal", is a reading like any other), `decide`, and either one grid move flown with the yaw of
the action's heading, or the end of the search:

- `found`: the `victim_found` event with the drone's plan (x, y) as the estimated position,
  then the mission's `on_found`; a declaration that is not `final` (one phone of several) is
  the event alone, and the search goes on;
- `give_up`, or a move asked for once `max_steps` moves have been flown: `search_failed`, land.

A move the motion shows stopped short (a wall) is flown back to the cell's centre and reported
to the searcher at the next decision as `blocked=True`, at the cell it is back in and with the
refused action's heading. A move off the grid is refused the same way without being flown (the
drone only turns to its heading). The heading told to the searcher is the one last commanded
(the autopilot holds it within `yaw_tol_deg`), so a flight sees what the evaluation of the same
searcher sees. Resumed after an interruption the searcher is not reset: it keeps what it learnt,
is told the cell the drone is at, and, if it has one, its `resume(cell)` is called.

Several phones (samples tagged with `tx_id`): a step's readings are per id
(`companion.flight.rss_phones`); a `MultiSearcher` (or a searcher with `reads_phones = True`)
gets them all, any other searcher follows the first id heard and is told that id's readings
only (a warning says so).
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
from companion.flight.rss_phones import StepView
from companion.policy import GridMeta
from companion.search.api import Choice, Observed, Searcher
from companion.search.multi import MultiSearcher
from sar_common.actions import ACTION_NAMES, HEADINGS_DEG

__all__ = ["SearchLoop", "reads_phones", "recentre", "run_loop"]


def reads_phones(searcher: object) -> bool:
    """Whether `searcher` takes every phone's readings (`Observed.readings`)."""
    return isinstance(searcher, MultiSearcher) or getattr(searcher, "reads_phones", False) is True


async def run_loop(rss: RssFailsafe, start: Callable[[], Awaitable[None]],
                   step: Callable[[float | None, RssReading], Awaitable[FlightResult | None]]
                   ) -> FlightResult:
    """`start`, then a fresh reading and a `step` until a step returns the flight's result (or
    a part of the flight ends it with `SearchEnded`)."""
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
    """The search of one flight driven by a `Searcher`, restartable; `run()` returns at the end.

    `threshold_dbm` is only reported (the searcher decides when it has found the victim).
    """

    def __init__(self, *, searcher: Searcher, grid: GridMeta, link: Link, pilot: Pilot,
                 rss: RssFailsafe, finishers: Finishers, recorder: FlightRecorder,
                 tally: Tally, options: FlightOptions, logger: logging.Logger,
                 rng: np.random.Generator, found_radius_m: float | None = None) -> None:
        """`found_radius_m`: the confidence radius a `victim_found` event carries."""
        self._searcher = searcher
        self._radius_m = found_radius_m
        self._view = StepView(multi=reads_phones(searcher))
        self._grid = grid
        self._link = link
        self._pilot = pilot
        self._rss = rss
        self._finishers = finishers
        self._recorder = recorder
        self._tally = tally
        self._opt = options
        self._log = logger
        self._rng = rng
        self._started = False
        self._blocked = False
        self._heading = 0.0
        tally.searcher = searcher.name

    async def run(self) -> FlightResult:
        """Search from where the drone is until found, given up, or ended by a failsafe."""
        return await run_loop(self._rss, self._start, self._step)

    async def _start(self) -> None:
        await recentre(self._pilot, self._opt)
        pilot = self._pilot
        p0 = self._link.position
        cell = pilot.state_here()
        if p0 is None or cell is None:
            raise LinkError("telemetry", "no position")
        pilot.arrival_boot_s = p0.boot_s
        self._rss.begin_step()
        self._tally.at(self._grid.center_plan(cell))
        if not self._started:
            self._heading = pilot.yaw_now() % 360.0
            self._searcher.reset(cell, self._heading, self._rng)
            self._started = True
            self._log.info("searcher %s from (%.2f, %.2f), heading %.0f deg",
                           self._searcher.name, *self._grid.center_plan(cell), self._heading)
        else:
            resume = getattr(self._searcher, "resume", None)
            if callable(resume):
                resume(cell)

    async def _step(self, rss_dbm: float | None, last: RssReading) -> FlightResult | None:
        """Decide on a fresh reading and fly the move; a result when the search is over."""
        o, grid, tally = self._opt, self._grid, self._tally
        cell = self._pilot.state_here()
        if cell is None:
            raise LinkError("telemetry", "no position")
        readings = await self._rss.phone_readings(last)
        viewed = self._view.view(cell, self._heading, rss_dbm, self._blocked, readings)
        obs, rss_dbm = viewed.obs, viewed.rss_dbm
        if readings is not None:
            tally.reading(rss_dbm, last.sample.t)
        if viewed.followed_now is not None:
            self._log.warning("the %s searcher keeps no belief per phone: it follows %s (the "
                              "first heard) and no other phone's readings", self._searcher.name,
                              viewed.followed_now)
            self._recorder.record("follow", tx_id=viewed.followed_now,
                                  searcher=self._searcher.name)
        t_dec = time.perf_counter()
        choice = self._searcher.decide(obs)
        decide_ms = (time.perf_counter() - t_dec) * 1e3
        tally.decide_ms.append(decide_ms)
        self._recorder.belief(self._searcher)  # the ground's heat map (at most 1 Hz), MCAP
        xy = grid.center_plan(cell)
        if choice.kind == "found":
            if not choice.final:
                self._declare(choice, obs)
                return None
            return await self._found(choice, obs)
        if choice.kind == "give_up":
            return await self._failed(choice.reason or "the searcher gave up", xy, rss_dbm)
        if tally.progress.steps >= o.max_steps:
            return await self._failed("step budget spent", xy, rss_dbm)
        action = choice.action
        yaw = HEADINGS_DEG[action]
        step: dict[str, Any] = {
            "step": tally.progress.steps + 1, "searcher": self._searcher.name,
            "cell": list(grid.cell(cell)), "xy": _xy(xy), "action": ACTION_NAMES[action],
            "rss_dbm": None if rss_dbm is None else round(rss_dbm, 3),
            "rss_seq": last.sample.seq, "rss_t": last.sample.t, "blocked_before": obs.blocked,
            "decide_ms": round(decide_ms, 4)}
        if readings is not None:
            step["heading_deg"] = obs.heading_deg
            step["readings"] = dict(readings)  # exact: a replay decides as the flight did
            target = getattr(self._searcher, "target", None) if self._view.multi else \
                self._view.followed
            if target:
                step["tx_id"] = target
        if choice.reason == "random":
            step["random"] = True  # the cell policy's replacement of a refused move
        elif choice.reason:
            step["reason"] = choice.reason
        target = grid.neighbour(cell, action)
        self._heading = yaw
        if target is None:
            # Off the grid: refused like a wall, without flying (turn to the heading only).
            cn, ce = grid.center_ned(cell)
            await self._pilot.fly_to(cn, ce, yaw, purpose="turn")
            tally.progress = tally.progress.blocked(action)
            self._blocked = True
            self._recorder.record("step", **step, outcome="off_grid")
            return None
        north, east = grid.target_ned(cell, action)
        step["target_xy"] = _xy(grid.center_plan(target))
        step["target_ned"] = [north, east]
        await self._link.move_to(north, east, -o.altitude_m, yaw)
        verdict = await self._pilot.fly_to(north, east, yaw, purpose="step", sent=True)
        wire = self._link.wire_mono
        latency = None if wire is None else (wire - last.received_mono) * 1e3
        if latency is not None:
            tally.latencies_ms.append(latency)
        step["latency_ms"] = None if latency is None else round(latency, 4)
        if verdict == "arrived":
            tally.progress = tally.progress.arrived(action, grid.spacing_m)
            tally.cells.append(grid.cell(target))
            tally.at(grid.center_plan(target))
            self._blocked = False
            self._recorder.record("step", **step, outcome="arrived",
                                  path_m=round(tally.progress.path_m, 3))
            self._recorder.report_status()
            return None
        tally.progress = tally.progress.blocked(action)
        self._blocked = True
        fix = self._recorder.fix()
        stopped_at = None if fix is None else fix.xy_list()
        self._recorder.record("step", **step, outcome="wall_blocked", stopped_at=stopped_at)
        self._recorder.event("wall_blocked", action=ACTION_NAMES[action],
                             cell=list(grid.cell(cell)), xy=_xy(xy), stopped_at=stopped_at,
                             steps=tally.progress.steps)
        cn, ce = grid.center_ned(cell)
        back = await self._pilot.fly_to(cn, ce, yaw, purpose="back")
        if back != "arrived":
            raise LinkError("search", "could not return to the cell after a wall block")
        return None

    def _declare(self, choice: Choice, obs: Observed) -> tuple[float, float]:
        """One `victim_found` event (MQTT and the flight log) for the phone `choice` names;
        the estimated position (where the drone is) is returned."""
        rec, tally = self._recorder, self._tally
        cell, rss_dbm = obs.cell, obs.rss_dbm
        progress = tally.progress
        fix = rec.fix()
        xy = fix.xy if fix is not None else self._grid.center_plan(cell)
        reason = choice.reason or f"declared by the {self._searcher.name} searcher"
        tx_id = choice.tx_id or self._view.followed or None
        self._log.warning("victim %sfound near (%.2f, %.2f) after %d steps, %.1f m: %s",
                          "" if tx_id is None else f"{tx_id} ", *xy, progress.steps,
                          progress.path_m, reason)
        sim = tally.search_sim_s()
        threshold = tally.threshold_dbm
        position = {"x": round(xy[0], 3), "y": round(xy[1], 3)}
        fields: dict[str, Any] = {
            "position": position, "cell": list(self._grid.cell(cell)),
            "xy": _xy(self._grid.center_plan(cell)),
            "rss_dbm": None if rss_dbm is None else round(rss_dbm, 3),
            "threshold_dbm": None if not math.isfinite(threshold) else round(threshold, 3),
            "searcher": self._searcher.name, "reason": reason, "steps": progress.steps,
            "path_m": round(progress.path_m, 3), "wall_blocks": progress.wall_blocks,
            "time_s": round(tally.search_wall_s(), 3),
            "sim_time_s": None if sim is None else round(sim, 3),
            "tx_id": tx_id, "final": choice.final}
        if obs.readings:  # what it was declared on (a replay of the flight decides the same)
            fields.update(heading_deg=obs.heading_deg, blocked_before=obs.blocked,
                          readings=dict(obs.readings))
        if tx_id is not None:
            fields["victim"] = tx_id  # the ground's name for it (docs/DESIGN.md section 7.4)
        if self._radius_m is not None:
            fields["radius_m"] = self._radius_m
        rec.event("victim_found", **fields)
        tally.declarations.append({
            "tx_id": tx_id, "position": [position["x"], position["y"]],
            "cell": fields["cell"], "steps": progress.steps, "path_m": fields["path_m"],
            "rss_dbm": fields["rss_dbm"], "final": choice.final, "reason": reason,
            "sim_time_s": fields["sim_time_s"]})
        return xy

    async def _found(self, choice: Choice, obs: Observed) -> FlightResult:
        """The last declaration: report it, then the mission's `on_found`."""
        self._finishers.begin()
        self._recorder.set_state("found")
        xy = self._declare(choice, obs)
        await self._finishers.after_found()
        reason = choice.reason or f"declared by the {self._searcher.name} searcher"
        return self._tally.result("found", reason, xy, obs.rss_dbm)

    async def _failed(self, reason: str, xy: tuple[float, float],
                      rss_dbm: float | None) -> FlightResult:
        progress = self._tally.progress
        self._log.error("search ended without the victim at (%.2f, %.2f): %s", *xy, reason)
        self._recorder.event("search_failed", reason=reason, searcher=self._searcher.name,
                             xy=_xy(xy), steps=progress.steps, path_m=round(progress.path_m, 3))
        await self._finishers.land()
        return self._tally.result("not_found", reason, None, rss_dbm)


def _xy(xy: tuple[float, float]) -> list[float]:
    """Plan (x, y) metres for a record, to the millimetre."""
    return [round(xy[0], 3), round(xy[1], 3)]
