"""The low-battery return: home along the known moves while the charge still covers the way.

`due()` runs beside the search (the supervisor's watchdogs) and returns once the charge left,
less `battery_reserve_pct`, lasts no longer than the way home: the shortest known path from
the cell the drone last rested at to the take-off cell (`HomeRoute`), flown at `speed_mps`
with `_LEG_S` per leg and a step's `_SLACK` for the move it may be in, plus the landing.
`fly_home()` then flies it: back to that cell, leg by leg (straight runs merged, the heading
kept), lands at home and reports `returned_low_battery`. Times are the autopilot's seconds
(its clock, as the battery drains on it); polling is on the wall clock.

Without a battery level from the autopilot (no report, or every report unknown) the return
never fires; the flight log says so once.
"""

from __future__ import annotations

import asyncio
import logging
import math
from dataclasses import dataclass

from companion.flight.battery import BatteryGauge, BatteryReading
from companion.flight.finishers import Finishers
from companion.flight.home_route import HomeRoute
from companion.flight.link import Link
from companion.flight.options import FlightOptions
from companion.flight.pilot import Pilot
from companion.flight.recorder import FlightRecorder
from companion.flight.result import FlightResult, Tally
from companion.policy import GridMeta
from sar_common.actions import ACTION_DXDY

__all__ = ["BatteryReturn", "ReturnCall"]

_POLL_S = 0.05
_LEG_S = 2.0
"""Autopilot seconds each leg costs beyond its length at speed (speeding up, settling)."""
_SLACK = 1.5
"""Steps of the grid added to the way home: the move the drone may be in when it is called."""
_LAND_MPS = 0.5
"""The slower of the autopilots' landing speeds (ArduCopter LAND_SPEED)."""
_LAND_EXTRA_S = 5.0
"""Touch-down detection and the disarm after it."""
_NO_LEVEL_S = 30.0
"""Wall seconds of search without a battery level before the flight log says so."""


@dataclass(frozen=True)
class ReturnCall:
    """Why the return began: the figures of the decision (autopilot seconds, %, m)."""

    cell: int
    level_pct: float
    seconds_left_s: float
    home_s: float
    home_m: float
    reading: BatteryReading


class BatteryReturn:
    """Watches the battery during the search; flies home along `route` when it must."""

    def __init__(self, *, link: Link, pilot: Pilot, finishers: Finishers,
                 recorder: FlightRecorder, tally: Tally, grid: GridMeta, route: HomeRoute,
                 options: FlightOptions, logger: logging.Logger, learn: bool) -> None:
        self._link = link
        self._pilot = pilot
        self._finishers = finishers
        self._recorder = recorder
        self._tally = tally
        self._grid = grid
        self.route = route
        self._opt = options
        self._log = logger
        self._learn = learn
        """Teach `route` the moves flown (a flight without the plan)."""
        self.gauge = BatteryGauge()
        self._learnt_upto = 0
        self._last: BatteryReading | None = None
        self.call: ReturnCall | None = None
        """The decision, once taken."""
        self.landed_pct: float | None = None
        self.home_xy: list[list[float]] = []
        """The cell centres the way home went through (plan metres), for the pictures."""
        link.wire.on_message.append(self._heard)

    def _heard(self, _msg: object) -> None:
        """Every message from the vehicle (on the loop): a new battery reading goes to the
        gauge at once, so that none is missed between two checks."""
        reading = self._link.state.battery
        if reading is not None and reading is not self._last:
            self._last = reading
            self.gauge.add(reading)

    def rested_cell(self) -> int:
        """The cell centre the search last stood at (the take-off cell before any)."""
        g = self._grid
        xy = self._tally.path_xy[-1] if self._tally.path_xy else g.center_plan(self.route.home)
        return g.state(*g.cell_of_plan(*xy))

    def home_seconds(self, cell: int) -> tuple[float, float]:
        """(autopilot seconds, metres) the way home from `cell` takes, landing included."""
        o = self._opt
        metres = self.route.distance_m(cell)
        if math.isfinite(metres):
            legs = len(self.route.legs(cell))
        else:  # no known way: twice the straight line, for the decision only
            hx, hy = self._grid.center_plan(self.route.home)
            cx, cy = self._grid.center_plan(cell)
            metres, legs = 2 * math.hypot(cx - hx, cy - hy), 8
        fly = (metres + _SLACK * self._grid.spacing_m) / o.speed_mps + (legs + 1) * _LEG_S
        return fly + o.altitude_m / _LAND_MPS + _LAND_EXTRA_S, metres

    def _learn_flown(self) -> None:
        """Moves between consecutive cells the search stood at (neighbours only) are free."""
        path, g = self._tally.path_xy, self._grid
        start = max(self._learnt_upto - 1, 0)
        cells = [g.state(*g.cell_of_plan(*xy)) for xy in path[start:]]
        for a, b in zip(cells, cells[1:], strict=False):
            action = _action_between(g, a, b)
            if action is not None:
                self.route.add_flown(a, b, action)
        self._learnt_upto = len(path)

    def check(self) -> ReturnCall | None:
        """Take in what is new; the call to return if it is due now."""
        self._heard(None)
        reading = self._last
        if self._learn:
            self._learn_flown()
        level = self.gauge.level_pct
        if level is None or reading is None:
            return None
        cell = self.rested_cell()
        home_s, home_m = self.home_seconds(cell)
        left = self.gauge.seconds_to(self._opt.battery_reserve_pct)
        if left is None or left > home_s:
            return None
        return ReturnCall(cell, level, left, home_s, home_m, reading)

    async def due(self) -> ReturnCall:
        """Returns when the charge left only just covers the way home (never without one)."""
        waited = 0.0
        told = False
        while True:
            call = self.check()
            if call is not None:
                self.call = call
                return call
            if not told and self.gauge.level_pct is None and waited > _NO_LEVEL_S:
                told = True
                self._log.warning("no battery level from the autopilot after %.0f s: the "
                                  "low-battery return cannot fire", waited)
                self._recorder.record("battery_unknown")
            await asyncio.sleep(_POLL_S)
            waited += _POLL_S

    async def fly_home(self, call: ReturnCall) -> FlightResult:
        """Back to the cell last stood at, home along the route, land; the flight's result."""
        o, rec, tally, g = self._opt, self._recorder, self._tally, self._grid
        self._finishers.begin()
        xy = g.center_plan(call.cell)
        self._log.warning("battery %.0f %%: %.0f s left above the %.0f %% reserve, the way home "
                          "takes %.0f s (%.1f m): returning", call.level_pct,
                          call.seconds_left_s, o.battery_reserve_pct, call.home_s, call.home_m)
        tally.failsafes.append("returned_low_battery")
        try:
            legs = self.route.legs(call.cell)
        except ValueError:
            legs = None
        rec.event("returned_low_battery",
                  reason=f"battery {call.level_pct:.0f} %: {call.seconds_left_s:.0f} s left "
                         f"above the {o.battery_reserve_pct:g} % reserve, the way home "
                         f"{call.home_s:.0f} s", battery=call.reading.json(),
                  level_pct=round(call.level_pct, 1), reserve_pct=o.battery_reserve_pct,
                  seconds_left_s=round(call.seconds_left_s, 1),
                  home_s=round(call.home_s, 1), home_path_m=round(call.home_m, 2),
                  xy=[round(xy[0], 3), round(xy[1], 3)], cell=list(g.cell(call.cell)),
                  legs=None if legs is None else len(legs), steps=tally.progress.steps)
        rec.set_state("returning")
        yaw = self._pilot.yaw_now()
        at = call.cell
        where = "home"
        for target in [call.cell, *(legs or [])]:
            n, e = g.center_ned(target)
            verdict = await self._pilot.fly_to(n, e, yaw, purpose="home")
            if verdict != "arrived":
                where = f"blocked on the way home at cell {list(g.cell(at))}"
                break
            at = target
            tally.at(g.center_plan(target))
            self.home_xy.append([round(v, 3) for v in g.center_plan(target)])
        if legs is None:
            where = "no known way home: landed where it was"
        if where != "home":
            self._log.error("low-battery return: %s; landing here", where)
            rec.event("failsafe", reason="battery_route_blocked", action="land", detail=where)
        await self._finishers.land()
        reading = self._link.state.battery
        self.landed_pct = None if reading is None else reading.remaining_pct
        rec.record("battery_landed", at_home=at == self.route.home,
                   battery=None if reading is None else reading.json())
        reason = "low battery: returned home" if at == self.route.home else \
            f"low battery: {where}"
        return tally.result("not_found", reason)

    def summary(self) -> dict[str, object]:
        """The flight summary's `battery` (None fields where unknown)."""
        last = self._link.state.battery
        call = self.call
        return {"returned_low_battery": call is not None,
                "level_at_return_pct": None if call is None else call.level_pct,
                "home_path_m": None if call is None else round(call.home_m, 2),
                "reserve_pct": self._opt.battery_reserve_pct,
                "landed_pct": self.landed_pct,
                "home_xy": list(self.home_xy),
                "last": None if last is None else last.json()}


def _action_between(grid: GridMeta, a: int, b: int) -> int | None:
    """The action that leads from cell `a` to its neighbour `b` (None: not neighbours)."""
    (ay, ax), (by, bx) = grid.cell(a), grid.cell(b)
    for action, (dx, dy) in enumerate(ACTION_DXDY):
        if (ax + dx, ay + dy) == (bx, by):
            return action
    return None
