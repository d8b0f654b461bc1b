"""MAVLink numbers as enums: message ids, commands, results, frames, type masks, mode flags.

The values are MAVLink's common dialect (https://mavlink.io/en/messages/common.html), only the
ones the project uses. The fake autopilot and the companion's MAVLink code both read them from
here, so a number is written once and named everywhere it is used.
"""

from __future__ import annotations

from enum import IntEnum, IntFlag

__all__ = [
    "Frame",
    "LandedState",
    "MASK_POSITION",
    "MASK_POSITION_YAW",
    "MavAutopilot",
    "MavCmd",
    "MavResult",
    "MavState",
    "MavType",
    "ModeFlag",
    "MsgId",
    "ParamType",
    "TypeMask",
]


class MsgId(IntEnum):
    """MAVLink message ids."""

    HEARTBEAT = 0
    SYS_STATUS = 1
    SET_MODE = 11
    PARAM_VALUE = 22
    GPS_RAW_INT = 24
    ATTITUDE = 30
    ATTITUDE_QUATERNION = 31
    LOCAL_POSITION_NED = 32
    GLOBAL_POSITION_INT = 33
    GPS_GLOBAL_ORIGIN = 49
    VFR_HUD = 74
    COMMAND_LONG = 76
    COMMAND_ACK = 77
    SET_POSITION_TARGET_LOCAL_NED = 84
    POSITION_TARGET_LOCAL_NED = 85
    BATTERY_STATUS = 147
    AUTOPILOT_VERSION = 148
    EKF_STATUS_REPORT = 193
    HOME_POSITION = 242
    MESSAGE_INTERVAL = 244
    EXTENDED_SYS_STATE = 245
    STATUSTEXT = 253


class MavCmd(IntEnum):
    """MAV_CMD ids (COMMAND_LONG / COMMAND_INT `command`)."""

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


class MavResult(IntEnum):
    """MAV_RESULT (COMMAND_ACK `result`)."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4
    IN_PROGRESS = 5


class MavAutopilot(IntEnum):
    """MAV_AUTOPILOT (HEARTBEAT `autopilot`)."""

    GENERIC = 0
    ARDUPILOTMEGA = 3
    INVALID = 8
    PX4 = 12


class MavType(IntEnum):
    """MAV_TYPE (HEARTBEAT `type`)."""

    GENERIC = 0
    QUADROTOR = 2
    GCS = 6
    ONBOARD_CONTROLLER = 18
    GIMBAL = 26
    ADSB = 27


class MavState(IntEnum):
    """MAV_STATE (HEARTBEAT `system_status`)."""

    BOOT = 1
    STANDBY = 3
    ACTIVE = 4


class LandedState(IntEnum):
    """MAV_LANDED_STATE (EXTENDED_SYS_STATE `landed_state`)."""

    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


class ModeFlag(IntFlag):
    """MAV_MODE_FLAG bits (HEARTBEAT `base_mode`, DO_SET_MODE param1)."""

    CUSTOM_MODE_ENABLED = 1
    TEST_ENABLED = 2
    AUTO_ENABLED = 4
    GUIDED_ENABLED = 8
    STABILIZE_ENABLED = 16
    HIL_ENABLED = 32
    MANUAL_INPUT_ENABLED = 64
    SAFETY_ARMED = 128


class Frame(IntEnum):
    """MAV_FRAME (the coordinate frames of setpoints and COMMAND_INT)."""

    GLOBAL = 0
    LOCAL_NED = 1
    GLOBAL_RELATIVE_ALT = 3
    GLOBAL_INT = 5
    GLOBAL_RELATIVE_ALT_INT = 6
    LOCAL_OFFSET_NED = 7
    BODY_NED = 8
    BODY_OFFSET_NED = 9


class TypeMask(IntFlag):
    """POSITION_TARGET_TYPEMASK: a set bit means "ignore this field"."""

    X = 0x1
    Y = 0x2
    Z = 0x4
    VX = 0x8
    VY = 0x10
    VZ = 0x20
    AX = 0x40
    AY = 0x80
    AZ = 0x100
    FORCE = 0x200
    YAW = 0x400
    YAW_RATE = 0x800
    POSITION = X | Y | Z
    VELOCITY = VX | VY | VZ
    ACCELERATION = AX | AY | AZ


MASK_POSITION_YAW = TypeMask.VELOCITY | TypeMask.ACCELERATION | TypeMask.YAW_RATE
"""Position and yaw, the rest ignored (2552): what MAVSDK's `set_position_ned` streams."""
MASK_POSITION = MASK_POSITION_YAW | TypeMask.YAW
"""Position only (3576)."""


class ParamType(IntEnum):
    """MAV_PARAM_TYPE (PARAM_VALUE / PARAM_SET `param_type`)."""

    UINT8 = 1
    INT8 = 2
    UINT16 = 3
    INT16 = 4
    UINT32 = 5
    INT32 = 6
    REAL32 = 9
