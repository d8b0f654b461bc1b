"""The `pymavlink` backend: MAVLink 2 messages encoded with pymavlink, sent as compid 191.

It does what a pymavlink script (or MAVProxy) does toward a real autopilot:

- companion heartbeat, type ONBOARD_CONTROLLER, 1 Hz;
- asks for the telemetry it needs with SET_MESSAGE_INTERVAL (ArduPilot streams little on a new
  link until asked; PX4 streams anyway and honours it);
- every COMMAND_LONG waits for its COMMAND_ACK, resent after 0.5 s up to 3 times;
- PX4: MIS_TAKEOFF_ALT set by PARAM_SET, arm, NAV_TAKEOFF (param7 NaN: use the parameter),
  setpoints streamed at 10 Hz for over a second, then DO_SET_MODE OFFBOARD, stream kept up;
- ArduPilot: DO_SET_MODE GUIDED, arm (retried while pre-arm checks still fail), NAV_TAKEOFF with
  param7 = altitude, then position targets that persist (sent when they change).
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import time
from typing import Any

from companion.flight.link_base import Link, LinkError
from companion.flight.mavwire import mavlink
from sar_common.mav.ids import MASK_POSITION_YAW, Frame, MsgId
from sar_common.mav.modes import CopterMode, Px4Mode, px4_main_sub

__all__ = ["PymavlinkLink"]

_STREAMS_US = {
    MsgId.LOCAL_POSITION_NED: 20_000,
    MsgId.ATTITUDE: 50_000,
    MsgId.SYS_STATUS: 500_000,
    MsgId.EXTENDED_SYS_STATE: 200_000,
    MsgId.BATTERY_STATUS: 1_000_000,   # ArduPilot sends it only when asked (traces/)
}
_HEALTH_BITS = (mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL)
_PREARM = mavlink.MAV_SYS_STATUS_PREARM_CHECK
_RETRYABLE = {mavlink.MAV_RESULT_TEMPORARILY_REJECTED, mavlink.MAV_RESULT_DENIED,
              mavlink.MAV_RESULT_FAILED}


class PymavlinkLink(Link):
    name = "pymavlink"

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._acks: dict[int, asyncio.Future[int]] = {}
        self._params: dict[str, asyncio.Future[float]] = {}
        self._tasks: list[asyncio.Task[None]] = []
        self._target: tuple[float, float, float, float] | None = None
        self._stream_hz = 0.0
        self.wire.on_message.append(self._on_message)

    # -- plumbing ----------------------------------------------------------------------------

    def _on_message(self, msg: Any) -> None:
        kind = msg.get_type()
        if kind == "COMMAND_ACK":
            fut = self._acks.get(msg.command)
            if fut is not None and not fut.done() and msg.result != mavlink.MAV_RESULT_IN_PROGRESS:
                fut.set_result(msg.result)
        elif kind == "PARAM_VALUE":
            name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode()
            fut2 = self._params.get(name.rstrip("\x00"))
            if fut2 is not None and not fut2.done():
                fut2.set_result(float(msg.param_value))

    async def open(self) -> None:
        await super().open()
        self._tasks.append(asyncio.create_task(self._heartbeat(), name="companion-heartbeat"))
        self._tasks.append(asyncio.create_task(self._stream(), name="setpoint-stream"))

    async def close(self) -> None:
        for task in self._tasks:
            task.cancel()
        for task in self._tasks:
            with contextlib.suppress(asyncio.CancelledError):
                await task
        self._tasks.clear()
        await super().close()

    async def _heartbeat(self) -> None:
        while True:
            self.wire.send_msg(self.wire.mav.heartbeat_encode(
                mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                mavlink.MAV_STATE_ACTIVE))
            await asyncio.sleep(1.0)

    async def _stream(self) -> None:
        """Re-send the current setpoint at `_stream_hz` (PX4 OFFBOARD needs > 2 Hz)."""
        while True:
            if self._stream_hz <= 0 or self._target is None:
                await asyncio.sleep(0.05)
                continue
            self._send_target()
            await asyncio.sleep(1.0 / self._stream_hz)

    def _send_target(self) -> None:
        if self._target is None:
            return
        n, e, d, yaw_deg = self._target
        yaw = math.radians(((yaw_deg + 180.0) % 360.0) - 180.0)
        boot_ms = int(time.monotonic() * 1000) & 0xFFFFFFFF
        self.wire.send_msg(self.wire.mav.set_position_target_local_ned_encode(
            boot_ms, 1, 1, Frame.LOCAL_NED, MASK_POSITION_YAW, n, e, d,
            0, 0, 0, 0, 0, 0, yaw, 0))

    async def _command(self, step: str, command: int, *params: float,
                       retries: int = 3, timeout_s: float = 0.5) -> int:
        """COMMAND_LONG to 1/1, resent until ACKed; returns MAV_RESULT."""
        p = list(params) + [0.0] * (7 - len(params))
        loop = asyncio.get_running_loop()
        for attempt in range(retries + 1):
            fut: asyncio.Future[int] = loop.create_future()
            self._acks[command] = fut
            self.wire.send_msg(self.wire.mav.command_long_encode(1, 1, command, attempt, *p))
            try:
                return await asyncio.wait_for(fut, timeout_s)
            except TimeoutError:
                continue
            finally:
                self._acks.pop(command, None)
        raise LinkError(step, f"no COMMAND_ACK for command {command} after {retries + 1} tries")

    async def _command_ok(self, step: str, command: int, *params: float,
                          until_s: float = 10.0) -> None:
        """Like `_command`, retrying refusals that may pass later, until `until_s`."""
        deadline = time.monotonic() + until_s
        while True:
            result = await self._command(step, command, *params)
            if result == mavlink.MAV_RESULT_ACCEPTED:
                return
            if result not in _RETRYABLE or time.monotonic() > deadline:
                raise LinkError(step, f"command {command} refused "
                                      f"({mavlink.enums['MAV_RESULT'][result].name})")
            await asyncio.sleep(0.3)

    async def _set_param(self, name: str, value: float) -> None:
        loop = asyncio.get_running_loop()
        for _ in range(4):
            fut: asyncio.Future[float] = loop.create_future()
            self._params[name] = fut
            self.wire.send_msg(self.wire.mav.param_set_encode(
                1, 1, name.encode(), value, mavlink.MAV_PARAM_TYPE_REAL32))
            try:
                got = await asyncio.wait_for(fut, 0.5)
            except TimeoutError:
                continue
            finally:
                self._params.pop(name, None)
            if math.isclose(got, value, rel_tol=1e-6):
                return
            raise LinkError("parameters", f"{name} set to {value:g} reads back {got:g}")
        raise LinkError("parameters", f"no PARAM_VALUE for {name}")

    def _px4(self) -> bool:
        return self.state.personality == "px4"

    # -- the flight --------------------------------------------------------------------------

    async def wait_healthy(self, timeout_s: float) -> None:
        for msg_id, interval_us in _STREAMS_US.items():
            with contextlib.suppress(LinkError):
                await self._command("telemetry", mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                                    msg_id, interval_us)
        with contextlib.suppress(LinkError):
            await self._command("telemetry", mavlink.MAV_CMD_REQUEST_MESSAGE,
                                mavlink.MAVLINK_MSG_ID_HOME_POSITION)

        def healthy() -> bool:
            st = self.state
            if st.position is None or st.sensors_health is None:
                return False
            present = st.sensors_present or 0
            need = _HEALTH_BITS | (_PREARM if present & _PREARM else 0)
            return st.sensors_health & need == need
        try:
            await self.wire.wait_for(healthy, timeout_s,
                                     "local position and healthy pre-arm checks")
        except TimeoutError as exc:
            raise LinkError("health", str(exc)) from None

    async def arm_and_takeoff(self, altitude_m: float, timeout_s: float) -> None:
        if self._px4():
            await self._set_param("MIS_TAKEOFF_ALT", altitude_m)
        else:
            await self._set_mode("guided", CopterMode.GUIDED, timeout_s)
        await self._command_ok("arm", mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, until_s=timeout_s)
        # Take off at once on the ACK: both autopilots disarm again after a few seconds on the
        # ground (ArduCopter DISARM_DELAY, PX4 COM_DISARM_PRFLT), a fraction of a second of
        # wall time at a high --speed, and the armed heartbeat may be a second away.
        alt = math.nan if self._px4() else altitude_m
        await self._command_ok("takeoff", mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan,
                               math.nan, math.nan, alt, until_s=5.0)
        await self.wait_altitude(altitude_m, timeout_s)

    async def _set_mode(self, step: str, mode: int, timeout_s: float) -> None:
        if self._px4():
            main, sub = px4_main_sub(mode)
            await self._command_ok(step, mavlink.MAV_CMD_DO_SET_MODE,
                                   mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub,
                                   until_s=timeout_s)
        else:
            await self._command_ok(step, mavlink.MAV_CMD_DO_SET_MODE,
                                   mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode,
                                   until_s=timeout_s)
        try:
            await self.wire.wait_for(lambda: self.state.custom_mode == mode, 3.0,
                                     f"the heartbeat to show mode {mode}")
        except TimeoutError as exc:
            raise LinkError(step, str(exc)) from None

    async def start_position_control(self, north_m: float, east_m: float, down_m: float,
                                     yaw_deg: float, timeout_s: float) -> None:
        self._target = (north_m, east_m, down_m, yaw_deg)
        if self._px4():
            # PX4 takes OFFBOARD only after setpoints have streamed for about a second.
            self._stream_hz = 10.0
            self._send_target()
            await asyncio.sleep(1.2)
            await self._set_mode("offboard", Px4Mode.OFFBOARD, timeout_s)
        else:
            if self.state.custom_mode != CopterMode.GUIDED:
                await self._set_mode("guided", CopterMode.GUIDED, timeout_s)
            self._send_target()

    async def set_position(self, north_m: float, east_m: float, down_m: float,
                           yaw_deg: float) -> None:
        self._target = (north_m, east_m, down_m, yaw_deg)
        self._send_target()

    async def land(self) -> None:
        self._stream_hz = 0.0
        await self._command_ok("land", mavlink.MAV_CMD_NAV_LAND, until_s=3.0)

    async def land_by_mode(self) -> None:
        self._stream_hz = 0.0
        mode, p2, p3 = self.land_mode_params()
        await self._command_ok("land", mavlink.MAV_CMD_DO_SET_MODE,
                               mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, p2, p3, until_s=3.0)
        await self.wait_mode("land", mode, 3.0)

    async def disarm(self) -> None:
        self._stream_hz = 0.0
        await self._command_ok("disarm", mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, until_s=3.0)

    async def return_to_launch(self) -> None:
        self._stream_hz = 0.0
        await self._command_ok("rtl", mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, until_s=3.0)
