"""The autopilot link's interface, which both backends (`mavsdk`, `pymavlink`) implement.

A backend flies the vehicle the way its library would fly the real autopilot: wait for the
vehicle and its health, arm, take off to the mission altitude, hand position control to the
companion (PX4: OFFBOARD with setpoints streamed faster than 2 Hz before and during it;
ArduPilot: GUIDED, position targets that persist), move the position setpoint, land or return.
The vehicle's state (heartbeat, position, landed state, STATUSTEXT) is read from the shared
`Wire` by both, so the flight loop sees the same thing whichever backend it runs. The backends
import only this module; `companion.flight.link` chooses one by name.
"""

from __future__ import annotations

import abc
import logging
import math
import time
from pathlib import Path
from typing import Literal

from companion.flight.mavwire import LinkUrl, Position, SetpointSent, VehicleState, Wire
from sar_common.mav.ids import LandedState, MavAutopilot
from sar_common.mav.modes import CopterMode, Px4Mode, position_control_mode, px4_main_sub
from sar_common.mav.signing import SigningKey

__all__ = ["Backend", "Link", "LinkError"]

Backend = Literal["mavsdk", "pymavlink"]

_STALE_POSITION_S = 1.0
"""A LOCAL_POSITION_NED older than this (wall s) says nothing about where the vehicle is."""


class LinkError(RuntimeError):
    """The autopilot refused, did not answer, or the link is gone. `step` says what failed."""

    def __init__(self, step: str, problem: str) -> None:
        self.step = step
        self.problem = problem
        super().__init__(f"{step}: {problem}")


class Link(abc.ABC):
    """One MAVLink vehicle as the flight loop sees it. Local NED metres, yaw in degrees."""

    name: Backend

    def __init__(self, url: LinkUrl, *, logger: logging.Logger, tlog: Path | None,
                 signing: SigningKey | None = None) -> None:
        self.url = url
        self.log = logger
        self.wire = Wire(url, logger=logger, tlog=tlog, signing=signing)
        self.last_setpoint: SetpointSent | None = None
        self.setpoints_on_wire = 0
        self._pending_target: tuple[float, float] | None = None
        self._first_wire: float | None = None
        self.wire.on_setpoint = self._setpoint_sent

    # -- shared ------------------------------------------------------------------------------

    @property
    def state(self) -> VehicleState:
        return self.wire.state

    @property
    def position(self) -> Position | None:
        return self.wire.state.position

    def heartbeat_age_s(self) -> float:
        return self.wire.state.heartbeat_age_s()

    async def open(self) -> None:
        """Open the socket (and the library); does not wait for the vehicle."""
        self.wire.open()

    async def wait_vehicle(self, timeout_s: float) -> None:
        """Wait for the autopilot's heartbeat (sysid 1, compid 1)."""
        try:
            await self.wire.wait_for(lambda: self.heartbeat_age_s() < 3.0, timeout_s,
                                     f"an autopilot heartbeat on {self.url}")
        except TimeoutError as exc:
            raise LinkError("connect", f"{exc} (is the autopilot sending to this port?)"
                            ) from None

    async def next_position(self, after_mono: float, timeout_s: float) -> Position:
        """The first LOCAL_POSITION_NED that arrived after `after_mono`."""
        def fresh() -> bool:
            p = self.wire.state.position
            return p is not None and p.mono > after_mono
        await self.wire.wait_for(fresh, timeout_s, "a position update")
        p = self.wire.state.position
        if p is None:
            raise LinkError("telemetry", "position vanished")
        return p

    async def wait_sane_position(self, timeout_s: float) -> Position:
        """A believed LOCAL_POSITION_NED (finite, no jump: `TelemetryGate`) younger than a
        second: what arming needs. `LinkError` naming what was refused otherwise."""
        def fresh() -> bool:
            p = self.wire.state.position
            return p is not None and time.monotonic() - p.mono < _STALE_POSITION_S
        try:
            await self.wire.wait_for(fresh, timeout_s, "a sane local position")
        except TimeoutError as exc:
            refused = dict(self.wire.gate.refused)
            raise LinkError("health", f"{exc}; refused so far: {refused or 'none'}") from None
        p = self.wire.state.position
        if p is None:
            raise LinkError("health", "position vanished")
        return p

    async def wait_altitude(self, altitude_m: float, timeout_s: float,
                            tolerance_m: float = 0.1) -> None:
        def up() -> bool:
            p = self.wire.state.position
            return p is not None and -p.down_m >= altitude_m - tolerance_m
        try:
            await self.wire.wait_for(up, timeout_s, f"the climb to {altitude_m:g} m")
        except TimeoutError as exc:
            raise LinkError("takeoff", str(exc)) from None

    def on_ground(self) -> bool:
        """Does the autopilot say it is on the ground (EXTENDED_SYS_STATE), with the position,
        if one is still coming, at the floor and at rest? (A position older than a second
        is no evidence either way: the autopilot's own landed state decides.)"""
        st = self.wire.state
        p = st.position
        if st.landed_state is not None and st.landed_state != LandedState.ON_GROUND:
            return False
        if p is None or time.monotonic() - p.mono > _STALE_POSITION_S:
            return st.landed_state == LandedState.ON_GROUND
        return -p.down_m < 0.15 and p.speed_mps < 0.2

    async def wait_landed(self, timeout_s: float) -> None:
        def down() -> bool:
            return (not self.wire.state.armed) or self.on_ground()
        try:
            await self.wire.wait_for(down, timeout_s, "the landing")
        except TimeoutError as exc:
            raise LinkError("land", str(exc)) from None

    async def wait_disarmed(self, timeout_s: float) -> None:
        """Wait for a heartbeat without the armed bit."""
        try:
            await self.wire.wait_for(lambda: not self.wire.state.armed, timeout_s,
                                     "a disarmed heartbeat")
        except TimeoutError as exc:
            raise LinkError("disarm", str(exc)) from None

    def _setpoint_sent(self, sp: SetpointSent) -> None:
        self.last_setpoint = sp
        self.setpoints_on_wire += 1
        if self._first_wire is None and self._pending_target is not None:
            n, e = self._pending_target
            if math.isclose(sp.north_m, n, abs_tol=1e-3) and math.isclose(sp.east_m, e,
                                                                           abs_tol=1e-3):
                self._first_wire = sp.mono

    async def move_to(self, north_m: float, east_m: float, down_m: float, yaw_deg: float
                      ) -> None:
        """Send a new position setpoint; `wire_mono` then says when it first left the socket."""
        self._pending_target = (north_m, east_m)
        self._first_wire = None
        await self.set_position(north_m, east_m, down_m, yaw_deg)

    @property
    def wire_mono(self) -> float | None:
        """When the last `move_to` target first went out on the wire (monotonic s)."""
        return self._first_wire

    async def close(self) -> None:
        self.wire.close()

    # -- per backend -------------------------------------------------------------------------

    @abc.abstractmethod
    async def wait_healthy(self, timeout_s: float) -> None:
        """Wait until the vehicle reports what arming needs (local position, pre-arm checks)."""

    @abc.abstractmethod
    async def arm_and_takeoff(self, altitude_m: float, timeout_s: float) -> None:
        """Arm and climb to `altitude_m` above the take-off point."""

    @abc.abstractmethod
    async def start_position_control(self, north_m: float, east_m: float, down_m: float,
                                     yaw_deg: float, timeout_s: float) -> None:
        """Enter OFFBOARD (PX4) or GUIDED (ArduPilot) holding the given setpoint."""

    @abc.abstractmethod
    async def set_position(self, north_m: float, east_m: float, down_m: float,
                           yaw_deg: float) -> None:
        """Move the position setpoint (local NED, metres; yaw degrees clockwise from north)."""

    def position_control_active(self) -> bool:
        """Does the last heartbeat show OFFBOARD (PX4) / GUIDED (ArduPilot)?"""
        want = position_control_mode(self.state.autopilot)
        return want is not None and self.state.custom_mode == want

    @abc.abstractmethod
    async def land(self) -> None:
        """Command a landing where the vehicle is."""

    def land_mode_params(self) -> tuple[int, float, float]:
        """DO_SET_MODE param1..3 and the `custom_mode` of the autopilot's LAND mode (PX4
        AUTO_LAND, ArduCopter LAND): the way down when NAV_LAND is refused."""
        if self.state.autopilot == MavAutopilot.PX4:
            main, sub = px4_main_sub(Px4Mode.AUTO_LAND)
            return int(Px4Mode.AUTO_LAND), float(main), float(sub)
        if self.state.autopilot == MavAutopilot.ARDUPILOTMEGA:
            return int(CopterMode.LAND), float(CopterMode.LAND), 0.0
        raise LinkError("land", "no LAND mode known for this autopilot")

    async def wait_mode(self, step: str, custom_mode: int, timeout_s: float) -> None:
        try:
            await self.wire.wait_for(lambda: self.state.custom_mode == custom_mode, timeout_s,
                                     f"the heartbeat to show mode {custom_mode}")
        except TimeoutError as exc:
            raise LinkError(step, str(exc)) from None

    @abc.abstractmethod
    async def land_by_mode(self) -> None:
        """Switch to the LAND mode (DO_SET_MODE) and see the heartbeat show it."""

    @abc.abstractmethod
    async def disarm(self) -> None:
        """Command a disarm (not forced: the autopilot refuses it in flight)."""

    @abc.abstractmethod
    async def return_to_launch(self) -> None:
        """Command a return to the take-off point (and landing there)."""

    def pause_setpoints(self, paused: bool) -> None:
        """Stop (or resume) putting position setpoints on the wire, e.g. while the link is lost."""
        self.wire.hold_setpoints = paused
