"""MAVLink numbers the core needs, and the typed values that cross the adapter boundary.

Inbound messages arrive as the frozen dataclasses below (built by `mavlink_adapter`);
outbound messages leave as `Msg(name, fields)` with MAVLink field names. Nothing here imports
pymavlink.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any

__all__ = [
    "Cmd", "Result", "State", "Landed", "Severity", "Msg", "Inbound", "Heartbeat", "Command",
    "SetMode", "PositionTarget", "ParamRequestRead", "ParamRequestList", "ParamSet",
    "MissionRequestList", "MissionCount", "MissionClearAll", "GpsGlobalOrigin", "Accepted",
    "RequestDataStream",
    "Other", "STREAM_IDS", "SENSOR", "TYPE_MASK",
]


class Cmd(IntEnum):
    """MAV_CMD ids handled by the fake autopilot."""

    NAV_LOITER_UNLIM = 17
    NAV_RETURN_TO_LAUNCH = 20
    NAV_LAND = 21
    NAV_TAKEOFF = 22
    CONDITION_YAW = 115
    DO_SET_MODE = 176
    DO_CHANGE_SPEED = 178
    DO_SET_HOME = 179
    DO_REPOSITION = 192
    PREFLIGHT_REBOOT_SHUTDOWN = 246
    MISSION_START = 300
    COMPONENT_ARM_DISARM = 400
    GET_MESSAGE_INTERVAL = 510
    SET_MESSAGE_INTERVAL = 511
    REQUEST_MESSAGE = 512
    REQUEST_AUTOPILOT_CAPABILITIES = 520


class Result(IntEnum):
    """MAV_RESULT."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4


class State(IntEnum):
    """MAV_STATE (heartbeat system_status)."""

    BOOT = 1
    STANDBY = 3
    ACTIVE = 4


class Landed(IntEnum):
    """MAV_LANDED_STATE."""

    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


class Severity(IntEnum):
    """MAV_SEVERITY."""

    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6


class SENSOR:
    """MAV_SYS_STATUS_SENSOR bits."""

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


class TYPE_MASK:
    """POSITION_TARGET_TYPEMASK bits (set = ignore)."""

    POS = 0x7
    VEL = 0x38
    ACC = 0x1C0
    FORCE = 0x200
    YAW = 0x400
    YAW_RATE = 0x800


# Message ids the telemetry scheduler can stream, by MAVLink name.
STREAM_IDS: dict[int, str] = {
    0: "HEARTBEAT",
    1: "SYS_STATUS",
    24: "GPS_RAW_INT",
    30: "ATTITUDE",
    31: "ATTITUDE_QUATERNION",
    32: "LOCAL_POSITION_NED",
    33: "GLOBAL_POSITION_INT",
    49: "GPS_GLOBAL_ORIGIN",
    74: "VFR_HUD",
    85: "POSITION_TARGET_LOCAL_NED",
    147: "BATTERY_STATUS",
    148: "AUTOPILOT_VERSION",
    193: "EKF_STATUS_REPORT",
    242: "HOME_POSITION",
    245: "EXTENDED_SYS_STATE",
}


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
