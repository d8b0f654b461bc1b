"""The typed values that cross the adapter boundary, and the autopilot's own MAVLink numbers.

Inbound messages arrive as the frozen dataclasses below (built by `mavlink_adapter`);
outbound messages leave as `Msg(name, fields)` with MAVLink field names. The numbers both ends
share (message ids, commands, results, frames, masks, modes) are `sar_common.mav`; here are
only those the autopilot alone sends (STATUSTEXT severities, SYS_STATUS sensor bits). Nothing
here imports pymavlink.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import IntEnum, IntFlag
from typing import Any

from sar_common.mav.ids import MsgId

__all__ = [
    "STREAM_IDS", "Accepted", "Command", "GpsGlobalOrigin", "Heartbeat", "Inbound",
    "MissionClearAll", "MissionCount", "MissionRequestList", "Msg", "Other", "ParamRequestList",
    "ParamRequestRead", "ParamSet", "PositionTarget", "RequestDataStream", "Sensor", "SetMode",
    "Severity",
]


class Severity(IntEnum):
    """MAV_SEVERITY."""

    EMERGENCY = 0
    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6


class Sensor(IntFlag):
    """MAV_SYS_STATUS_SENSOR bits (SYS_STATUS present/enabled/health)."""

    GYRO = 0x1
    ACCEL = 0x2
    MAG = 0x4
    ABS_PRESSURE = 0x8
    GPS = 0x20
    VISION_POSITION = 0x80
    Z_ALTITUDE_CONTROL = 0x2000
    XY_POSITION_CONTROL = 0x4000
    MOTOR_OUTPUTS = 0x8000
    AHRS = 0x200000
    LOGGING = 0x1000000
    BATTERY = 0x2000000
    PREARM_CHECK = 0x10000000


STREAM_IDS: frozenset[MsgId] = frozenset({
    MsgId.HEARTBEAT, MsgId.SYS_STATUS, MsgId.GPS_RAW_INT, MsgId.ATTITUDE,
    MsgId.ATTITUDE_QUATERNION, MsgId.LOCAL_POSITION_NED, MsgId.GLOBAL_POSITION_INT,
    MsgId.GPS_GLOBAL_ORIGIN, MsgId.VFR_HUD, MsgId.POSITION_TARGET_LOCAL_NED,
    MsgId.BATTERY_STATUS, MsgId.AUTOPILOT_VERSION, MsgId.EKF_STATUS_REPORT,
    MsgId.HOME_POSITION, MsgId.EXTENDED_SYS_STATE,
})
"""Message ids a client may set an interval for or request (SET_MESSAGE_INTERVAL,
REQUEST_MESSAGE); `messages.BUILDERS` builds all but HEARTBEAT and AUTOPILOT_VERSION."""


@dataclass(frozen=True, slots=True)
class Msg:
    """One outbound message: MAVLink message name and its fields (SI-free wire units)."""

    name: str
    fields: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class Inbound:
    """Base of inbound values: who sent it (sysid, compid)."""

    src_system: int
    src_component: int


@dataclass(frozen=True, slots=True)
class Heartbeat(Inbound):
    type: int
    autopilot: int


@dataclass(frozen=True, slots=True)
class Command(Inbound):
    """COMMAND_LONG or COMMAND_INT (`is_int`; then x, y are degE7 in params[4], params[5])."""

    command: int
    params: tuple[float, float, float, float, float, float, float]
    target_system: int
    target_component: int
    is_int: bool = False
    frame: int = 0


@dataclass(frozen=True, slots=True)
class SetMode(Inbound):
    target_system: int
    base_mode: int
    custom_mode: int


@dataclass(frozen=True, slots=True)
class PositionTarget(Inbound):
    """SET_POSITION_TARGET_LOCAL_NED (m, m/s, rad, rad/s)."""

    target_system: int
    target_component: int
    frame: int
    type_mask: int
    x: float
    y: float
    z: float
    vx: float
    vy: float
    vz: float
    yaw: float
    yaw_rate: float


@dataclass(frozen=True, slots=True)
class ParamRequestRead(Inbound):
    target_system: int
    target_component: int
    param_id: str
    param_index: int


@dataclass(frozen=True, slots=True)
class ParamRequestList(Inbound):
    target_system: int
    target_component: int


@dataclass(frozen=True, slots=True)
class ParamSet(Inbound):
    """PARAM_SET; `raw` is the wire float, to be decoded per the personality's encoding."""

    target_system: int
    target_component: int
    param_id: str
    raw: bytes
    param_type: int


@dataclass(frozen=True, slots=True)
class MissionRequestList(Inbound):
    target_system: int
    target_component: int
    mission_type: int


@dataclass(frozen=True, slots=True)
class MissionCount(Inbound):
    target_system: int
    target_component: int
    count: int
    mission_type: int


@dataclass(frozen=True, slots=True)
class MissionClearAll(Inbound):
    target_system: int
    target_component: int
    mission_type: int


@dataclass(frozen=True, slots=True)
class GpsGlobalOrigin(Inbound):
    """SET_GPS_GLOBAL_ORIGIN (degE7, mm AMSL)."""

    target_system: int
    latitude: int
    longitude: int
    altitude: int


@dataclass(frozen=True, slots=True)
class RequestDataStream(Inbound):
    """REQUEST_DATA_STREAM (the old rate request MAVProxy uses toward ArduPilot)."""

    target_system: int
    target_component: int
    stream_id: int
    rate_hz: float
    start: bool


@dataclass(frozen=True, slots=True)
class Accepted(Inbound):
    """A message accepted and used only for counting (ODOMETRY, VISION_POSITION_ESTIMATE...)."""

    name: str


@dataclass(frozen=True, slots=True)
class Other(Inbound):
    """Any other well-formed message: ignored."""

    name: str
