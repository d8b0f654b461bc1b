"""Flying the vehicle for the search: take-off, position control, one setpoint at a time.

A move is judged from the position stream alone (`MoveMonitor`): arrived at the setpoint, or
stopped short of it (a wall: the autopilot holds the vehicle at its clearance). What an autopilot
says about the block (a STATUSTEXT, if any) is not needed, so every autopilot is flown alike.
"""

from __future__ import annotations

import logging
import math
import time
from typing import Literal

from companion.flight.intervention import InterventionWatch
from companion.flight.link import Link, LinkError
from companion.flight.motion import MoveMonitor
from companion.flight.options import FlightOptions
from companion.flight.recorder import FlightRecorder
from companion.policy import GridMeta

__all__ = ["Pilot", "Verdict"]

Verdict = Literal["arrived", "blocked"]


class Pilot:
    """Moves the vehicle on the search grid at the search altitude (local NED metres)."""

    def __init__(self, *, link: Link, grid: GridMeta, options: FlightOptions,
                 recorder: FlightRecorder, logger: logging.Logger) -> None:
        self._link = link
        self._grid = grid
        self._opt = options
        self._recorder = recorder
        self._log = logger
        self.trace_xy: list[tuple[float, float]] = []
        """Every position seen during the moves, plan frame (for the trajectory plot)."""
        self.arrival_boot_s: float | None = None
        """The last arrival on the autopilot's clock (time_boot_ms, s)."""
        self.watch = InterventionWatch(link)
        """Someone else disarming the vehicle or changing its mode (checked by `fly_to`)."""

    async def take_off(self) -> None:
        """Health, arming, the climb, then position control at the nearest cell centre."""
        o = self._opt
        await self._link.wait_healthy(o.prepare_timeout_s)
        await self._link.wait_sane_position(o.prepare_timeout_s)  # never arm without one
        await self._link.arm_and_takeoff(o.altitude_m, o.prepare_timeout_s)
        self._recorder.set_state("armed")
        await self.start_position_control()
        self._recorder.record("position_control", backend=self._link.name,
                              personality=self._link.state.personality)

    async def start_position_control(self) -> None:
        """OFFBOARD / GUIDED holding the nearest cell centre at the search altitude."""
        n, e = self.nearest_centre_ned()
        await self._link.start_position_control(n, e, -self._opt.altitude_m, self.yaw_now(),
                                                self._opt.prepare_timeout_s)
        self.watch.expect_position_control()

    async def hold(self) -> None:
        """Hold at the nearest cell centre (the setpoint only; no wait for it)."""
        n, e = self.nearest_centre_ned()
        await self._link.move_to(n, e, -self._opt.altitude_m, self.yaw_now())

    def yaw_now(self) -> float:
        yaw = self._link.state.yaw_deg
        return 0.0 if yaw is None else yaw

    def state_here(self) -> int | None:
        """The grid cell (iy*nx + ix) nearest to the vehicle, None before the first position."""
        p = self._link.position
        if p is None:
            return None
        g = self._grid
        return g.state(*g.cell_of_plan(*g.plan_of_ned(p.north_m, p.east_m)))

    def nearest_centre_ned(self) -> tuple[float, float]:
        state = self.state_here()
        return (0.0, 0.0) if state is None else self._grid.center_ned(state)

    def horizontal_error(self, north_m: float, east_m: float) -> float:
        p = self._link.position
        return math.inf if p is None else math.hypot(p.north_m - north_m, p.east_m - east_m)

    async def fly_to(self, north_m: float, east_m: float, yaw_deg: float, *, purpose: str,
                     sent: bool = False) -> Verdict:
        """Fly to a setpoint (already sent with `sent`); "blocked" when the vehicle stopped
        short of it. `LinkError` when neither happens within `move_timeout_s`;
        `OutsideIntervention` when someone else disarms the vehicle or changes its mode."""
        o = self._opt
        if not sent:
            await self._link.move_to(north_m, east_m, -o.altitude_m, yaw_deg)
        deadline = time.monotonic() + o.move_timeout_s
        judge = MoveMonitor(north_m, east_m, yaw_deg, arrival_tol_m=o.arrival_tol_m,
                            settled_tol_m=o.settled_tol_m, yaw_tol_deg=o.yaw_tol_deg)
        grid = self._grid
        late = LinkError(purpose, f"no arrival at N {north_m:.2f} E {east_m:.2f} within "
                                  f"{o.move_timeout_s:g} s")
        while True:
            intervention = self.watch.check()
            if intervention is not None:
                raise intervention
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise late
            try:
                p = await self._link.next_position(time.monotonic(), remaining)
            except TimeoutError:
                # No position at all until the deadline (a vehicle that landed on its own,
                # say): the same failure as no arrival, not an internal error.
                raise late from None
            intervention = self.watch.check()
            if intervention is not None:
                raise intervention
            self.trace_xy.append(grid.plan_of_ned(p.north_m, p.east_m))
            verdict = judge.update(p, self._link.state.yaw_deg)
            if verdict == "arrived":
                self.arrival_boot_s = p.boot_s
            if verdict is not None:
                return verdict
