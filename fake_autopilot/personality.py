"""The two personalities as data: mode numbers, heartbeat fields, versions, parameters.

PX4 (MAV_AUTOPILOT_PX4): custom_mode = main << 16 | sub << 24. ArduCopter
(MAV_AUTOPILOT_ARDUPILOTMEGA): custom_mode is the Copter mode number. The core works on
`Behaviour`, which each personality maps its own modes to and from.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from enum import Enum

from fake_autopilot.protocol import SENSOR, State

__all__ = ["Behaviour", "Param", "ParamType", "Personality", "PX4", "ARDUPILOT", "get"]


class Behaviour(Enum):
    """What a mode makes the vehicle do (no RC stick input exists here)."""

    MANUAL = "manual"      # stick modes: hold position, as with centred sticks
    HOLD = "hold"
    POSITION = "position"  # PX4 OFFBOARD, ArduPilot GUIDED
    TAKEOFF = "takeoff"
    LAND = "land"
    RTL = "rtl"
    READY = "ready"
    MISSION = "mission"


class ParamType:
    """MAV_PARAM_TYPE."""

    UINT8 = 1
    INT8 = 2
    UINT16 = 3
    INT16 = 4
    UINT32 = 5
    INT32 = 6
    REAL32 = 9


_INT_FMT = {ParamType.UINT8: "<B", ParamType.INT8: "<b", ParamType.UINT16: "<H",
            ParamType.INT16: "<h", ParamType.UINT32: "<I", ParamType.INT32: "<i"}


@dataclass(frozen=True)
class Param:
    """A parameter's name, default value and MAVLink type; `read_only` ones ignore PARAM_SET."""

    name: str
    default: float
    type: int = ParamType.REAL32
    read_only: bool = False


def _px4(main: int, sub: int = 0) -> int:
    return (main << 16) | (sub << 24)


# PX4 main modes and AUTO sub modes.
PX4_MODES: dict[int, tuple[str, Behaviour]] = {
    _px4(1): ("MANUAL", Behaviour.MANUAL),
    _px4(2): ("ALTCTL", Behaviour.MANUAL),
    _px4(3): ("POSCTL", Behaviour.MANUAL),
    _px4(4, 1): ("AUTO_READY", Behaviour.READY),
    _px4(4, 2): ("AUTO_TAKEOFF", Behaviour.TAKEOFF),
    _px4(4, 3): ("AUTO_LOITER", Behaviour.HOLD),
    _px4(4, 4): ("AUTO_MISSION", Behaviour.MISSION),
    _px4(4, 5): ("AUTO_RTL", Behaviour.RTL),
    _px4(4, 6): ("AUTO_LAND", Behaviour.LAND),
    _px4(5): ("ACRO", Behaviour.MANUAL),
    _px4(6): ("OFFBOARD", Behaviour.POSITION),
    _px4(7): ("STABILIZED", Behaviour.MANUAL),
}

# ArduCopter mode numbers (the subset a multicopter without RC can sensibly be put into).
COPTER_MODES: dict[int, tuple[str, Behaviour]] = {
    0: ("STABILIZE", Behaviour.MANUAL),
    1: ("ACRO", Behaviour.MANUAL),
    2: ("ALT_HOLD", Behaviour.MANUAL),
    3: ("AUTO", Behaviour.MISSION),
    4: ("GUIDED", Behaviour.POSITION),
    5: ("LOITER", Behaviour.HOLD),
    6: ("RTL", Behaviour.RTL),
    7: ("CIRCLE", Behaviour.HOLD),
    9: ("LAND", Behaviour.LAND),
    11: ("DRIFT", Behaviour.MANUAL),
    13: ("SPORT", Behaviour.MANUAL),
    16: ("POSHOLD", Behaviour.MANUAL),
    17: ("BRAKE", Behaviour.HOLD),
    21: ("SMART_RTL", Behaviour.RTL),
}
# Copter modes whose heartbeat carries MAV_MODE_FLAG_GUIDED_ENABLED (observed: GUIDED, LAND,
# BRAKE; by the same rule the other autopilot modes).
_COPTER_AUTOPILOT_MODES = frozenset({3, 4, 6, 7, 9, 17, 21})

_COMMON_FAKE_PARAMS = (
    Param("FAKE_WALL_HITS", 0, ParamType.INT32, read_only=True),
    Param("FAKE_SP_REFUSED", 0, ParamType.INT32, read_only=True),
    Param("FAKE_BAD_FRAMES", 0, ParamType.INT32, read_only=True),
)


@dataclass(frozen=True)
class Personality:
    """One autopilot's outward behaviour, as data."""

    name: str
    autopilot: int                      # MAV_AUTOPILOT
    modes: dict[int, tuple[str, Behaviour]]
    mode_of: dict[Behaviour, int]       # the mode the core switches to for a behaviour
    boot_mode: int
    capabilities: int
    flight_sw_version: int
    flight_custom_version: bytes
    uid2: bytes
    params: tuple[Param, ...]
    param_bytewise: bool                # PX4 packs integers into the float's bytes
    default_streams_hz: dict[int, float]  # msg id -> Hz streamed on a new link unprompted
    extra_heartbeat_on_arm: bool
    echo_index_on_named_read: bool      # ArduPilot answers a read by name with index 65535
    position_frames: frozenset[int]     # SET_POSITION_TARGET_LOCAL_NED frames accepted
    home_lat_deg: float
    home_lon_deg: float
    home_alt_m: float
    land_speed_mps: float
    takeoff_speed_mps: float
    disarm_after_land_s: float          # sim seconds on the ground after touchdown
    vtol_state: int
    versions_text: tuple[str, ...] = field(default=())

    def mode_name(self, custom_mode: int) -> str:
        entry = self.modes.get(custom_mode)
        return entry[0] if entry else f"MODE({custom_mode})"

    def behaviour(self, custom_mode: int) -> Behaviour | None:
        entry = self.modes.get(custom_mode)
        return entry[1] if entry else None

    def base_mode(self, custom_mode: int, armed: bool) -> int:
        """Heartbeat base_mode (MAV_MODE_FLAG bits)."""
        flags = 1  # CUSTOM_MODE_ENABLED
        if self.autopilot == 3:
            flags |= 16 | 64  # STABILIZE_ENABLED | MANUAL_INPUT_ENABLED, as ArduCopter sends
            if custom_mode in _COPTER_AUTOPILOT_MODES:
                flags |= 8  # GUIDED_ENABLED
        if armed:
            flags |= 128
        return flags

    def system_status(self, *, booting: bool, armed: bool, flying: bool) -> int:
        """PX4: ACTIVE when armed. ArduCopter: ACTIVE only while flying (STANDBY armed on the
        ground, as recorded)."""
        if booting:
            return State.BOOT
        if self.autopilot == 3:
            return State.ACTIVE if armed and flying else State.STANDBY
        return State.ACTIVE if armed else State.STANDBY

    def sensors(self, *, position_ok: bool, position_control: bool, armable: bool,
                armed: bool) -> tuple[int, int, int]:
        """SYS_STATUS (present, enabled, health) bitmasks."""
        if self.autopilot == 3:
            present = 0x5371FC2F
            enabled = 0x5361FC2F & ~(SENSOR.XY_POSITION_CONTROL | SENSOR.Z_ALTITUDE_CONTROL)
            health = 0x4751FC2F & ~(SENSOR.XY_POSITION_CONTROL | SENSOR.Z_ALTITUDE_CONTROL)
            if position_control:
                enabled |= SENSOR.XY_POSITION_CONTROL | SENSOR.Z_ALTITUDE_CONTROL
                health |= SENSOR.XY_POSITION_CONTROL | SENSOR.Z_ALTITUDE_CONTROL
            if not position_ok:
                health &= ~SENSOR.GPS
            if armed:
                health |= 0x200000
        else:
            sensors = (SENSOR.GYRO | SENSOR.ACCEL | SENSOR.MAG | SENSOR.ABS_PRESSURE
                       | SENSOR.GPS | SENSOR.VISION_POSITION | SENSOR.Z_ALTITUDE_CONTROL
                       | SENSOR.XY_POSITION_CONTROL | SENSOR.MOTOR_OUTPUTS | SENSOR.AHRS
                       | SENSOR.BATTERY)
            present = sensors | SENSOR.PREARM_CHECK
            enabled = present
            health = sensors
            if not position_ok:
                health &= ~(SENSOR.GPS | SENSOR.VISION_POSITION)
        if armable:
            health |= SENSOR.PREARM_CHECK
        return present, enabled, health

    def encode_param(self, value: float, ptype: int) -> float:
        """The float that goes into PARAM_VALUE.param_value."""
        if ptype == ParamType.REAL32 or not self.param_bytewise:
            return float(value)
        fmt = _INT_FMT.get(ptype, "<i")
        raw = struct.pack(fmt, int(value)).ljust(4, b"\0")
        return float(struct.unpack("<f", raw)[0])

    def decode_param(self, raw: bytes, ptype: int) -> float:
        """The value a PARAM_SET carries, from the wire float's 4 bytes."""
        as_float = float(struct.unpack("<f", raw)[0])
        if ptype == ParamType.REAL32 or not self.param_bytewise:
            return as_float
        fmt = _INT_FMT.get(ptype, "<i")
        size = struct.calcsize(fmt)
        return float(struct.unpack(fmt, raw[:size])[0])


def _px4_params(takeoff_alt_m: float, speed_mps: float) -> tuple[Param, ...]:
    i32 = ParamType.INT32
    return (
        Param("MAV_SYS_ID", 1, i32, read_only=True),
        Param("MAV_COMP_ID", 1, i32, read_only=True),
        Param("SYS_AUTOSTART", 10015, i32),
        Param("MAV_TYPE", 2, i32, read_only=True),
        Param("MIS_TAKEOFF_ALT", takeoff_alt_m),
        Param("MPC_XY_CRUISE", speed_mps),
        Param("MPC_XY_VEL_MAX", speed_mps),
        Param("MPC_ACC_HOR", 2.0),
        Param("MPC_Z_VEL_MAX_UP", 1.5),
        Param("MPC_TKO_SPEED", 1.2),
        Param("MPC_LAND_SPEED", 0.7),
        Param("MPC_YAWRAUTO_MAX", 90.0),
        Param("COM_DISARM_LAND", 2.0),
        Param("COM_DISARM_PRFLT", 10.0),
        Param("COM_OF_LOSS_T", 1.0),
        Param("COM_OBL_RC_ACT", 4, i32),
        Param("COM_DL_LOSS_T", 10, i32),
        Param("NAV_DLL_ACT", 3, i32),
        Param("BAT_LOW_THR", 0.15),
        Param("BAT_CRIT_THR", 0.07),
        Param("BAT_EMERGEN_THR", 0.05),
        Param("COM_LOW_BAT_ACT", 3, i32),
        Param("RTL_RETURN_ALT", takeoff_alt_m),
        *_COMMON_FAKE_PARAMS,
    )


def _copter_params(takeoff_alt_m: float, speed_mps: float) -> tuple[Param, ...]:
    i8, i16, i32 = ParamType.INT8, ParamType.INT16, ParamType.INT32
    return (
        Param("FORMAT_VERSION", 120, i16, read_only=True),
        Param("MAV_SYSID", 1, i16),
        Param("MAV_GCS_SYSID", 255, i16),
        Param("FRAME_CLASS", 1, i8),
        Param("FRAME_TYPE", 0, i8),
        Param("ARMING_CHECK", 1, i32),
        Param("DISARM_DELAY", 10, i8),
        Param("LAND_SPEED", 50, i16),
        Param("PILOT_TKOFF_ALT", 0),
        Param("WP_YAW_BEHAVIOR", 2, i8),
        Param("WPNAV_SPEED", speed_mps * 100),
        Param("WPNAV_SPEED_UP", 250),
        Param("WPNAV_ACCEL", 200),
        Param("GUID_TIMEOUT", 3),
        Param("GUID_OPTIONS", 0, i32),
        Param("RTL_ALT", takeoff_alt_m * 100, i32),
        Param("FS_GCS_ENABLE", 0, i8),
        Param("FS_GCS_TIMEOUT", 5),
        Param("BATT_CAPACITY", 3300, i32),
        Param("BATT_LOW_VOLT", 10.5),
        Param("BATT_CRT_VOLT", 0),
        Param("BATT_FS_LOW_ACT", 2, i8),
        Param("BATT_FS_CRT_ACT", 1, i8),
        Param("EK3_SRC1_POSXY", 3, i8),
        Param("MIS_TOTAL", 0, i16, read_only=True),
        Param("MOT_THST_HOVER", 0.35),
        Param("STAT_RUNTIME", 0, i32, read_only=True),
        *_COMMON_FAKE_PARAMS,
    )


PX4_DEFAULT_STREAMS: dict[int, float] = {
    1: 2.0, 24: 2.0, 30: 20.0, 31: 20.0, 32: 20.0, 33: 10.0, 74: 4.0, 147: 1.0, 242: 0.5,
    245: 2.0,
}


def build(name: str, takeoff_alt_m: float, speed_mps: float) -> Personality:
    """The personality called `name` (px4 or ardupilot) with mission-derived defaults."""
    if name == "px4":
        return Personality(
            name="px4", autopilot=12, modes=PX4_MODES,
            mode_of={Behaviour.HOLD: _px4(4, 3), Behaviour.LAND: _px4(4, 6),
                     Behaviour.RTL: _px4(4, 5), Behaviour.TAKEOFF: _px4(4, 2),
                     Behaviour.POSITION: _px4(6)},
            boot_mode=_px4(4, 3),
            # MISSION_FLOAT|PARAM_FLOAT|MISSION_INT|COMMAND_INT|PARAM_ENCODE_BYTEWISE|
            # SET_POSITION_TARGET_LOCAL_NED|SET_POSITION_TARGET_GLOBAL_INT|MAVLINK2
            capabilities=0x1 | 0x2 | 0x4 | 0x8 | 0x10 | 0x80 | 0x100 | 0x2000,
            flight_sw_version=(1 << 24) | (15 << 16) | (0 << 8) | 255,
            flight_custom_version=b"fakepx4\0", uid2=b"",
            params=_px4_params(takeoff_alt_m, speed_mps), param_bytewise=True,
            default_streams_hz=PX4_DEFAULT_STREAMS, extra_heartbeat_on_arm=True,
            echo_index_on_named_read=False, position_frames=frozenset({1, 8}),
            home_lat_deg=47.397742, home_lon_deg=8.545594, home_alt_m=488.0,
            land_speed_mps=0.7, takeoff_speed_mps=1.2, disarm_after_land_s=2.0,
            vtol_state=0,
        )
    if name == "ardupilot":
        return Personality(
            name="ardupilot", autopilot=3, modes=COPTER_MODES,
            mode_of={Behaviour.HOLD: 17, Behaviour.LAND: 9, Behaviour.RTL: 6,
                     Behaviour.TAKEOFF: 4, Behaviour.POSITION: 4},
            boot_mode=0,
            # As recorded (0xFBEF) without FTP (0x20): no MAVLink FTP server here.
            capabilities=0xFBEF & ~0x20,
            flight_sw_version=0x04070000,
            flight_custom_version=b"f6e2bfd1", uid2=b"3d1219c7c4c5404aa\0",
            params=_copter_params(takeoff_alt_m, speed_mps), param_bytewise=False,
            default_streams_hz={}, extra_heartbeat_on_arm=False,
            echo_index_on_named_read=True, position_frames=frozenset({1, 7, 8, 9}),
            home_lat_deg=-35.363261, home_lon_deg=149.165230, home_alt_m=584.09,
            land_speed_mps=0.5, takeoff_speed_mps=1.2, disarm_after_land_s=0.5,
            vtol_state=3,
            versions_text=("ArduCopter V4.7.0-dev (f6e2bfd1)",
                           "3d1219c7c4c5404aaa1f6d2a48adfda4", "Frame: QUAD/PLUS"),
        )
    raise ValueError(f"unknown personality {name!r} (px4 or ardupilot)")


PX4 = "px4"
ARDUPILOT = "ardupilot"


def get(name: str, takeoff_alt_m: float = 1.5, speed_mps: float = 1.0) -> Personality:
    """Alias of `build`."""
    return build(name, takeoff_alt_m, speed_mps)
