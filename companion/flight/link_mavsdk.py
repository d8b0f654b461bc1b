"""The `mavsdk` backend: the native MAVSDK binding (`mavsdk.asyncio`, MAVSDK 4.x).

MAVSDK runs on a `raw://` connection: its outgoing frames go out through our socket (UDP or TCP)
(`Wire.send_raw`, so they land in the .tlog and setpoints can be timed on the wire) and every
datagram from the autopilot is passed to it unchanged. Everything else is plain MAVSDK:
`Action` arms, takes off, lands and returns; `Offboard` streams the position setpoint at 20 Hz
(PX4 OFFBOARD; MAVSDK maps it to GUIDED on ArduPilot); `Telemetry` gives health and sets rates.

The configuration is MAVSDK's companion-computer preset with the component id changed to 191:
`Configuration.create_manual(1, 191, ...)` would do the ids but sends heartbeats of type
GENERIC (0), while the contract is ONBOARD_CONTROLLER (18), which the preset sends.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
from typing import Any

from mavsdk import logging as mavsdk_logging
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk, System
from mavsdk.asyncio.plugins.action import ActionAsync, ActionError
from mavsdk.asyncio.plugins.mavlink_direct import (
    MavlinkDirectAsync,
    MavlinkDirectError,
    MavlinkMessage,
)
from mavsdk.asyncio.plugins.offboard import OffboardAsync, OffboardError, PositionNedYaw
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from companion.flight.link_base import Link, LinkError
from sar_common.mav.ids import MavCmd, ModeFlag, MsgId

__all__ = ["MavsdkLink"]


class MavsdkLink(Link):
    name = "mavsdk"

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._mavsdk: Mavsdk | None = None
        self._system: System | None = None
        self._action: ActionAsync | None = None
        self._offboard: OffboardAsync | None = None
        self._telemetry: TelemetryAsync | None = None
        self._direct: MavlinkDirectAsync | None = None

    async def open(self) -> None:
        await super().open()
        config = Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER)
        config.system_id = 1
        config.component_id = 191
        mavsdk_logging.log_subscribe(self._mavsdk_log)
        self._mavsdk = Mavsdk(config)
        # The private binding object is the only place the raw-bytes API is exposed. Subscribe
        # before adding the connection, so that not even the first heartbeat is lost.
        raw = self._mavsdk._mavsdk  # noqa: SLF001
        raw.subscribe_raw_bytes_to_be_sent(self.wire.send_raw)
        await self._mavsdk.add_any_connection("raw://")
        self.wire.on_raw = raw.pass_received_raw_bytes

    def _mavsdk_log(self, level: mavsdk_logging.LogLevel, message: str, file: str | None,
                    line: int) -> bool:
        """MAVSDK's own log lines (on its threads) into ours, instead of its coloured stdout."""
        if "No raw connection available" in message:  # expected: we subscribe first
            return True
        py_level = {mavsdk_logging.LogLevel.DEBUG: logging.DEBUG,
                    mavsdk_logging.LogLevel.INFO: logging.DEBUG,
                    mavsdk_logging.LogLevel.WARN: logging.WARNING}.get(level, logging.ERROR)
        self.log.log(py_level, "MAVSDK: %s", message)
        return True

    async def close(self) -> None:
        self.wire.on_raw = None
        if self._mavsdk is not None:
            self._mavsdk.destroy()
            self._mavsdk = None
            mavsdk_logging.log_unsubscribe()
        await super().close()

    async def wait_vehicle(self, timeout_s: float) -> None:
        await super().wait_vehicle(timeout_s)
        if self._system is None:
            if self._mavsdk is None:
                raise LinkError("connect", "open() first")
            system = await self._mavsdk.first_autopilot(timeout_s=timeout_s)
            if system is None:
                raise LinkError("connect", f"MAVSDK found no autopilot on {self.url}")
            self._system = system
            self._action = ActionAsync(system)
            self._offboard = OffboardAsync(system)
            self._telemetry = TelemetryAsync(system)
            self._direct = MavlinkDirectAsync(system)

    def _plugins(self) -> tuple[ActionAsync, OffboardAsync, TelemetryAsync]:
        if self._action is None or self._offboard is None or self._telemetry is None:
            raise LinkError("connect", "no vehicle yet (wait_vehicle first)")
        return self._action, self._offboard, self._telemetry

    async def wait_healthy(self, timeout_s: float) -> None:
        _, _, telemetry = self._plugins()
        for setter, hz in ((telemetry.set_rate_position_velocity_ned, 50.0),
                           (telemetry.set_rate_attitude_euler, 20.0),
                           (telemetry.set_rate_landed_state, 5.0),
                           (telemetry.set_rate_in_air, 5.0),
                           (telemetry.set_rate_battery, 1.0)):  # BATTERY_STATUS
            try:
                await setter(hz)
            except Exception as exc:  # noqa: BLE001 - a rate the vehicle refuses is not fatal
                self.log.debug("MAVSDK set rate: %s", exc)
        # Health and "armable" come from SYS_STATUS, which Telemetry has no rate setter for and
        # which ArduPilot does not stream on a new link until asked: ask through MavlinkDirect.
        await self._message_interval(MsgId.SYS_STATUS, 500_000)

        async def healthy() -> None:
            async for health in telemetry.subscribe_health():
                if health.is_local_position_ok and health.is_armable:
                    return
        try:
            await asyncio.wait_for(healthy(), timeout_s)
        except TimeoutError:
            raise LinkError("health", f"MAVSDK health not ok after {timeout_s:g} s "
                                      "(local position / armable)") from None
        await self.wire.wait_for(lambda: self.position is not None, timeout_s,
                                 "LOCAL_POSITION_NED")

    async def _message_interval(self, msg_id: int, interval_us: int) -> None:
        if self._direct is None:
            return
        fields = {"target_system": 1, "target_component": 1,
                  "command": int(MavCmd.SET_MESSAGE_INTERVAL),
                  "confirmation": 0, "param1": int(msg_id), "param2": interval_us, "param3": 0,
                  "param4": 0, "param5": 0, "param6": 0, "param7": 0}
        try:
            await asyncio.wait_for(self._direct.send_command(MavlinkMessage(
                message_name="COMMAND_LONG", system_id=1, component_id=191,
                target_system_id=1, target_component_id=1,
                fields_json=json.dumps(fields))), 3.0)
        except (MavlinkDirectError, TimeoutError) as exc:
            self.log.warning("SET_MESSAGE_INTERVAL %d refused or unanswered: %s", msg_id, exc)

    async def _retry(self, step: str, call: Any, timeout_s: float) -> None:
        """Run a MAVSDK action until it succeeds or `timeout_s` passes (pre-arm can lag)."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout_s
        while True:
            try:
                await call()
                return
            except (ActionError, OffboardError) as exc:
                if loop.time() > deadline:
                    raise LinkError(step, f"MAVSDK: {exc}") from exc
                self.log.info("%s refused (%s); retrying", step, exc)
                await asyncio.sleep(0.3)

    async def arm_and_takeoff(self, altitude_m: float, timeout_s: float) -> None:
        action, _, _ = self._plugins()
        await self._retry("takeoff altitude",
                          lambda: action.set_takeoff_altitude(altitude_m), 5.0)
        await self._retry("arm", action.arm, timeout_s)
        await self._retry("takeoff", action.takeoff, 5.0)
        await self.wait_altitude(altitude_m, timeout_s)

    async def start_position_control(self, north_m: float, east_m: float, down_m: float,
                                     yaw_deg: float, timeout_s: float) -> None:
        _, offboard, _ = self._plugins()
        with contextlib.suppress(OffboardError):
            await offboard.set_position_ned(PositionNedYaw(north_m, east_m, down_m, yaw_deg))
        # MAVSDK now streams the setpoint at 20 Hz; PX4 wants about a second of it first.
        await asyncio.sleep(1.2)
        await self._retry("offboard", offboard.start, timeout_s)

    async def set_position(self, north_m: float, east_m: float, down_m: float,
                           yaw_deg: float) -> None:
        _, offboard, _ = self._plugins()
        try:
            await offboard.set_position_ned(PositionNedYaw(north_m, east_m, down_m, yaw_deg))
        except OffboardError as exc:
            raise LinkError("setpoint", f"MAVSDK: {exc}") from exc

    async def land(self) -> None:
        action, _, _ = self._plugins()
        # Once the vehicle has left OFFBOARD, MAVSDK stops its setpoint stream by itself.
        await self._retry("land", action.land, 3.0)

    async def land_by_mode(self) -> None:
        if self._direct is None:
            raise LinkError("land", "no vehicle yet (wait_vehicle first)")
        mode, p2, p3 = self.land_mode_params()
        fields = {"target_system": 1, "target_component": 1,
                  "command": int(MavCmd.DO_SET_MODE), "confirmation": 0,
                  "param1": int(ModeFlag.CUSTOM_MODE_ENABLED), "param2": p2, "param3": p3,
                  "param4": 0, "param5": 0, "param6": 0, "param7": 0}
        try:
            ack = await asyncio.wait_for(self._direct.send_command(MavlinkMessage(
                message_name="COMMAND_LONG", system_id=1, component_id=191,
                target_system_id=1, target_component_id=1,
                fields_json=json.dumps(fields))), 5.0)
            result = json.loads(ack.fields_json or "{}").get("result")
        except (MavlinkDirectError, TimeoutError, ValueError) as exc:
            raise LinkError("land", f"DO_SET_MODE LAND unanswered: {exc}") from exc
        if result != 0:
            raise LinkError("land", f"DO_SET_MODE LAND refused (MAV_RESULT {result})")
        await self.wait_mode("land", mode, 3.0)

    async def disarm(self) -> None:
        action, _, _ = self._plugins()
        await self._retry("disarm", action.disarm, 3.0)

    async def return_to_launch(self) -> None:
        action, _, _ = self._plugins()
        await self._retry("rtl", action.return_to_launch, 3.0)
