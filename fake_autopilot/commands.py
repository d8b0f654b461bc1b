"""COMMAND_LONG and COMMAND_INT: a handler per MAV_CMD, and the one COMMAND_ACK of each.

`execute` looks the command up in `HANDLERS`; anything not there is UNSUPPORTED, never silence
(MAVLINK.md). A handler returns the MAV_RESULT and may queue messages that follow the ACK
(`Call.after`, e.g. the AUTOPILOT_VERSION a REQUEST_MESSAGE asks for). A parameter that cannot
be converted (NaN or infinite where an integer is needed) makes the command DENIED.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from fake_autopilot import messages
from fake_autopilot.personality import Behaviour
from fake_autopilot.protocol import STREAM_IDS, Command, Msg, Severity
from fake_autopilot.telemetry import Streams, global_to_ned
from fake_autopilot.vehicle import Vehicle
from sar_common.mav.ids import MavCmd, MavResult, ModeFlag, MsgId
from sar_common.mav.modes import custom_mode_of_command

__all__ = ["FORCE_MAGIC", "HANDLERS", "Call", "execute"]

FORCE_MAGIC = 21196          # param2 of a forced arm or disarm
MAX_CHANGE_SPEED_MPS = 20.0
REBOOT_AUTOPILOT = 1         # PREFLIGHT_REBOOT_SHUTDOWN param1


@dataclass
class Call:
    """One command being handled: what it asks, where it came from, what follows the ACK."""

    vehicle: Vehicle
    streams: Streams
    cmd: Command
    link: int
    after: list[Msg] = field(default_factory=list)

    @property
    def params(self) -> tuple[float, float, float, float, float, float, float]:
        return self.cmd.params


Handler = Callable[[Call], MavResult]


def execute(vehicle: Vehicle, streams: Streams, cmd: Command, link: int
            ) -> tuple[MavResult, list[Msg]]:
    """Run `cmd`: its result and the messages to send after the ACK, on `link`."""
    call = Call(vehicle, streams, cmd, link)
    handler = HANDLERS.get(cmd.command)
    if handler is None:
        return MavResult.UNSUPPORTED, []
    try:
        return handler(call), call.after
    except (ValueError, OverflowError):
        return MavResult.DENIED, []


def _arm_disarm(c: Call) -> MavResult:
    p = c.params
    force = abs(p[1] - FORCE_MAGIC) < 0.5
    return c.vehicle.arm(force) if p[0] >= 0.5 else c.vehicle.disarm(force)


def _do_set_mode(c: Call) -> MavResult:
    p = c.params
    if not int(p[0]) & ModeFlag.CUSTOM_MODE_ENABLED:
        return MavResult.DENIED
    v = c.vehicle
    return v.set_mode(custom_mode_of_command(v.p.autopilot, p[1], p[2]))


def _takeoff(c: Call) -> MavResult:
    return c.vehicle.takeoff(c.params[6])


def _mode_command(behaviour: Behaviour) -> Handler:
    def handler(c: Call) -> MavResult:
        return c.vehicle.mode_command(behaviour)
    return handler


def _reposition(c: Call) -> MavResult:
    return c.vehicle.reposition(c.cmd)


def _condition_yaw(c: Call) -> MavResult:
    p = c.params
    return c.vehicle.condition_yaw(p[0], p[2], p[3])


def _change_speed(c: Call) -> MavResult:
    speed = c.params[1]
    if math.isfinite(speed) and 0 < speed <= MAX_CHANGE_SPEED_MPS:
        c.vehicle.speed_override = speed
        return MavResult.ACCEPTED
    return MavResult.DENIED


def _set_home(c: Call) -> MavResult:
    """Home here (param1 1), or at a lat/lon inside the building (floor level)."""
    p, v = c.params, c.vehicle
    if p[0] >= 0.5:
        v.home = (v.kin.n, v.kin.e, v.kin.d)
    else:
        if not (math.isfinite(p[4]) and math.isfinite(p[5])):
            return MavResult.DENIED
        lat, lon = (p[4] * 1e-7, p[5] * 1e-7) if c.cmd.is_int else (p[4], p[5])
        n, e = global_to_ned(v.origin[0], v.origin[1], lat, lon)
        x, y = v.kin.plan_xy(n, e)
        if not (0 <= x <= v.size_m[0] and 0 <= y <= v.size_m[1]):
            v.out.text(Severity.WARNING, "Home refused: outside the building")
            return v.p.refused
        v.home = (n, e, 0.0)
    c.after.append(messages.home_position(v))
    return MavResult.ACCEPTED


def _reboot(c: Call) -> MavResult:
    v = c.vehicle
    if int(c.params[0]) == REBOOT_AUTOPILOT:
        if v.armed:
            return MavResult.DENIED
        v.reset()
        v.out.heartbeat_now = True
        v.out.text(Severity.INFO, "Rebooting (simulated)")
    return MavResult.ACCEPTED


def _mission_start(c: Call) -> MavResult:
    c.vehicle.out.text(Severity.WARNING, "No mission loaded")
    return c.vehicle.p.refused


def _message_id(param1: float) -> int | None:
    """A message id from param1 (None: out of range)."""
    return int(param1) if 0 <= param1 <= 65535 else None


def _set_message_interval(c: Call) -> MavResult:
    mid, interval_us = _message_id(c.params[0]), c.params[1]
    if mid is None or not (math.isfinite(interval_us) and -1 <= interval_us <= 2**31 - 1):
        return MavResult.DENIED
    if mid != MsgId.HEARTBEAT:
        c.streams.set_interval_us(c.link, mid, interval_us)
    return MavResult.ACCEPTED


def _get_message_interval(c: Call) -> MavResult:
    mid = _message_id(c.params[0])
    if mid is None:
        return MavResult.DENIED
    c.vehicle.out.send(messages.message_interval(mid, c.streams.interval_us(c.link, mid)),
                       c.link)
    return MavResult.ACCEPTED


def _request_message(c: Call) -> MavResult:
    mid, v = _message_id(c.params[0]), c.vehicle
    if mid is None:
        return MavResult.DENIED
    if mid == MsgId.AUTOPILOT_VERSION:
        c.after.append(messages.autopilot_version(v.p))
    elif mid == MsgId.HOME_POSITION:
        if v.home_set:    # as recorded: ACCEPTED, but silent until home exists
            c.after.append(messages.home_position(v))
    elif mid == MsgId.GPS_GLOBAL_ORIGIN:
        if v.home_set:
            c.after.append(messages.gps_global_origin(v))
    elif mid == MsgId.HEARTBEAT:
        c.after.append(messages.heartbeat(v))
    elif mid in STREAM_IDS:
        msg = messages.build(v, mid)
        if msg is not None:
            c.after.append(msg)
    else:
        return MavResult.UNSUPPORTED
    return MavResult.ACCEPTED


def _autopilot_capabilities(c: Call) -> MavResult:
    c.after.append(messages.autopilot_version(c.vehicle.p))
    return MavResult.ACCEPTED


HANDLERS: dict[int, Handler] = {
    MavCmd.COMPONENT_ARM_DISARM: _arm_disarm,
    MavCmd.DO_SET_MODE: _do_set_mode,
    MavCmd.NAV_TAKEOFF: _takeoff,
    MavCmd.NAV_LAND: _mode_command(Behaviour.LAND),
    MavCmd.NAV_RETURN_TO_LAUNCH: _mode_command(Behaviour.RTL),
    MavCmd.NAV_LOITER_UNLIM: _mode_command(Behaviour.HOLD),
    MavCmd.DO_REPOSITION: _reposition,
    MavCmd.CONDITION_YAW: _condition_yaw,
    MavCmd.DO_CHANGE_SPEED: _change_speed,
    MavCmd.DO_SET_HOME: _set_home,
    MavCmd.PREFLIGHT_REBOOT_SHUTDOWN: _reboot,
    MavCmd.MISSION_START: _mission_start,
    MavCmd.SET_MESSAGE_INTERVAL: _set_message_interval,
    MavCmd.GET_MESSAGE_INTERVAL: _get_message_interval,
    MavCmd.REQUEST_MESSAGE: _request_message,
    MavCmd.REQUEST_AUTOPILOT_CAPABILITIES: _autopilot_capabilities,
}
"""MAV_CMD -> handler: every command the autopilot answers with more than UNSUPPORTED."""
