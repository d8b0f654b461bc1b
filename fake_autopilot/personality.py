"""The two personalities as data: modes, heartbeat fields, versions, parameters, and the rules
in which PX4 and ArduCopter differ toward their clients.

The core never asks which autopilot it is: each difference is a field here, named for what it
does (`offboard`, `takeoff_is_a_mode`, `frames`...), with the recorded behaviour it follows.
The mode numbers are `sar_common.mav.modes`; the core works on `Behaviour`, which each
personality maps its own modes to and from.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum

from fake_autopilot.params import Param, ParamStore, copter_params, px4_params
from fake_autopilot.physics import Battery
from fake_autopilot.protocol import Sensor
from fake_autopilot.setpoints import FrameRule
from sar_common.mav.ids import Frame, MavAutopilot, MavResult, MavState, ModeFlag, MsgId
from sar_common.mav.modes import CopterMode, Px4Mode

__all__ = ["BatteryRule", "Behaviour", "DisarmRule", "Personality", "SensorBits", "SlowStart",
           "build"]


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


POSITION_CONTROLLED = frozenset({Behaviour.POSITION, Behaviour.RTL, Behaviour.HOLD,
                                 Behaviour.LAND})
"""Behaviours that need (and show in SYS_STATUS) the position controller."""


@dataclass(frozen=True)
class SlowStart:
    """ArduCopter's recorded slow start (sim seconds since boot), replayed with --slow-ekf."""

    boot_s: float = 2.0             # heartbeat BOOT, "Arm: System not initialised"
    origin_s: float = 20.0          # home and GPS_GLOBAL_ORIGIN exist
    armable_manual_s: float = 23.6  # arming in a stick mode possible
    gps_s: float = 41.6             # position estimate: LOCAL_POSITION_NED, arming in GUIDED


@dataclass(frozen=True)
class BatteryRule:
    """Where the battery failsafe returns and lands: two parameters, as fractions or volts."""

    rtl_param: str
    land_param: str
    in_volts: bool = False
    rtl_floor: float = float("-inf")   # ArduPilot never lets the levels go below these
    land_floor: float = float("-inf")

    def thresholds(self, params: ParamStore, battery: Battery) -> tuple[float, float]:
        """(fraction that triggers RTL, fraction that triggers LAND)."""
        rtl, land = params[self.rtl_param], params[self.land_param]
        if self.in_volts:
            span = battery.FULL_V - battery.EMPTY_V
            rtl, land = (rtl - battery.EMPTY_V) / span, (land - battery.EMPTY_V) / span
        return max(rtl, self.rtl_floor), max(land, self.land_floor)


@dataclass(frozen=True)
class DisarmRule:
    """Automatic disarm: after touchdown, and when armed but never taken off (sim seconds)."""

    preflight_param: str
    after_land_param: str | None = None   # None: the fixed `after_land_s`
    after_land_s: float = 0.0

    def after_land(self, params: ParamStore) -> float:
        return params[self.after_land_param] if self.after_land_param else self.after_land_s


@dataclass(frozen=True)
class SensorBits:
    """SYS_STATUS present/enabled/health bitmasks and what changes them."""

    present: int
    enabled: int
    healthy: int
    control: int = 0          # enabled and healthy only while position-controlled
    position: int = 0         # unhealthy without a position estimate
    armed_healthy: int = 0    # healthy only while armed

    def __post_init__(self) -> None:
        # Plain ints: `~` of an IntFlag keeps only the named bits, which would drop the rest.
        for name in ("present", "enabled", "healthy", "control", "position", "armed_healthy"):
            object.__setattr__(self, name, int(getattr(self, name)))

    def report(self, *, position_ok: bool, position_control: bool, armable: bool,
               armed: bool) -> tuple[int, int, int]:
        """(present, enabled, health)."""
        enabled, health = self.enabled, self.healthy
        if position_control:
            enabled |= self.control
            health |= self.control
        if not position_ok:
            health &= ~self.position
        if armed:
            health |= self.armed_healthy
        if armable:
            health |= int(Sensor.PREARM_CHECK)
        return self.present, enabled, health


@dataclass(frozen=True)
class Personality:
    """One autopilot's outward behaviour, as data."""

    name: str
    autopilot: MavAutopilot
    modes: Mapping[int, Behaviour]      # custom_mode -> what it makes the vehicle do
    mode_of: Mapping[Behaviour, int]    # the mode the core switches to for a behaviour
    boot_mode: int
    # heartbeat and SYS_STATUS
    base_flags: ModeFlag                # base_mode bits besides SAFETY_ARMED
    guided_flag_modes: frozenset[int]   # modes whose heartbeat has GUIDED_ENABLED
    guided_flag_quirks: bool            # ... also while booting and once after leaving one
    active_only_in_flight: bool         # system_status ACTIVE only while flying (else armed)
    extra_heartbeat_on_arm: bool
    sensors: SensorBits
    vtol_state: int
    # AUTOPILOT_VERSION
    capabilities: int
    flight_sw_version: int
    flight_custom_version: bytes
    uid2: bytes
    # parameters and telemetry
    params: tuple[Param, ...]
    param_bytewise: bool                # PX4 packs integers into the float's bytes
    echo_index_on_named_read: bool      # ArduPilot answers a read by name with index 65535
    stream_rates_hz: Mapping[int, float]  # msg id -> Hz once streaming unprompted
    streams_unprompted: bool            # PX4 streams on a new link; ArduPilot waits to be asked
    # the vehicle
    home_lat_deg: float
    home_lon_deg: float
    home_alt_m: float
    land_speed_mps: float
    takeoff_speed_mps: float
    disarm: DisarmRule
    battery: BatteryRule
    slow_start: SlowStart | None        # the recorded slow start --slow-ekf replays
    # answers to commands
    refused: MavResult                  # a refused command (PX4 DENIED, ArduPilot FAILED)
    unknown_mode_result: MavResult
    unknown_mode_text: str              # STATUSTEXT, formatted with `mode`
    arm_text: str
    origin_on_arm: bool                 # GPS_GLOBAL_ORIGIN re-sent at arming
    disarm_notice_param: str | None     # PARAM_VALUE sent at every disarm, as recorded
    # position control
    frames: Mapping[int, FrameRule]     # SET_POSITION_TARGET_LOCAL_NED frames accepted
    offboard: bool
    """PX4 OFFBOARD: entering it and arming in it need a live setpoint stream, losing the stream
    is a failsafe, and setpoints above the floor fly an armed vehicle off the ground. Otherwise
    (ArduPilot GUIDED) targets persist without streaming and take-off is a command."""
    position_mode_clears_target: bool   # GUIDED starts with no target: hold where it is
    faces_travel_without_yaw: bool      # WP_YAW_BEHAVIOR: no yaw given, face the way it goes
    hold_faces_travel: bool             # PX4 Hold / goto turns toward a far target
    takeoff_is_a_mode: bool
    """PX4: take-off is AUTO_TAKEOFF (altitude MIS_TAKEOFF_ALT or an AMSL param7, accepted in
    the air as a hold, ends in Hold). Otherwise (ArduPilot) take-off happens inside GUIDED
    (param7 relative or PILOT_TKOFF_ALT, refused in the air, targets received during the climb
    applied at its end)."""
    reposition_behaviour: Behaviour     # DO_REPOSITION: PX4 Hold at the point, ArduPilot GUIDED
    versions_text: tuple[str, ...] = field(default=())

    def behaviour(self, custom_mode: int) -> Behaviour | None:
        return self.modes.get(custom_mode)

    def base_mode(self, custom_mode: int, armed: bool) -> int:
        """Heartbeat base_mode (MAV_MODE_FLAG bits)."""
        flags = self.base_flags
        if custom_mode in self.guided_flag_modes:
            flags |= ModeFlag.GUIDED_ENABLED
        if armed:
            flags |= ModeFlag.SAFETY_ARMED
        return int(flags)

    def system_status(self, *, booting: bool, armed: bool, flying: bool) -> MavState:
        """PX4: ACTIVE when armed. ArduCopter: ACTIVE only while flying (STANDBY armed on the
        ground, as recorded)."""
        if booting:
            return MavState.BOOT
        active = armed and (flying or not self.active_only_in_flight)
        return MavState.ACTIVE if active else MavState.STANDBY


STREAM_RATES_HZ: dict[int, float] = {
    MsgId.SYS_STATUS: 2.0, MsgId.GPS_RAW_INT: 2.0, MsgId.ATTITUDE: 20.0,
    MsgId.ATTITUDE_QUATERNION: 20.0, MsgId.LOCAL_POSITION_NED: 20.0,
    MsgId.GLOBAL_POSITION_INT: 10.0, MsgId.VFR_HUD: 4.0, MsgId.BATTERY_STATUS: 1.0,
    MsgId.HOME_POSITION: 0.5, MsgId.EXTENDED_SYS_STATE: 2.0,
}
"""PX4 SITL's unprompted streams (Hz, sim); ArduPilot with --ardupilot-streams too."""

PX4_MODES: dict[int, Behaviour] = {
    Px4Mode.MANUAL: Behaviour.MANUAL, Px4Mode.ALTCTL: Behaviour.MANUAL,
    Px4Mode.POSCTL: Behaviour.MANUAL, Px4Mode.AUTO_READY: Behaviour.READY,
    Px4Mode.AUTO_TAKEOFF: Behaviour.TAKEOFF, Px4Mode.AUTO_LOITER: Behaviour.HOLD,
    Px4Mode.AUTO_MISSION: Behaviour.MISSION, Px4Mode.AUTO_RTL: Behaviour.RTL,
    Px4Mode.AUTO_LAND: Behaviour.LAND, Px4Mode.ACRO: Behaviour.MANUAL,
    Px4Mode.OFFBOARD: Behaviour.POSITION, Px4Mode.STABILIZED: Behaviour.MANUAL,
}

COPTER_MODES: dict[int, Behaviour] = {
    CopterMode.STABILIZE: Behaviour.MANUAL, CopterMode.ACRO: Behaviour.MANUAL,
    CopterMode.ALT_HOLD: Behaviour.MANUAL, CopterMode.AUTO: Behaviour.MISSION,
    CopterMode.GUIDED: Behaviour.POSITION, CopterMode.LOITER: Behaviour.HOLD,
    CopterMode.RTL: Behaviour.RTL, CopterMode.CIRCLE: Behaviour.HOLD,
    CopterMode.LAND: Behaviour.LAND, CopterMode.DRIFT: Behaviour.MANUAL,
    CopterMode.SPORT: Behaviour.MANUAL, CopterMode.POSHOLD: Behaviour.MANUAL,
    CopterMode.BRAKE: Behaviour.HOLD, CopterMode.SMART_RTL: Behaviour.RTL,
}
# Copter modes whose heartbeat carries MAV_MODE_FLAG_GUIDED_ENABLED (observed: GUIDED, LAND,
# BRAKE; by the same rule the other autopilot modes).
_COPTER_GUIDED_FLAG_MODES = frozenset({
    CopterMode.AUTO, CopterMode.GUIDED, CopterMode.RTL, CopterMode.CIRCLE, CopterMode.LAND,
    CopterMode.BRAKE, CopterMode.SMART_RTL})

_PX4_SENSORS = (Sensor.GYRO | Sensor.ACCEL | Sensor.MAG | Sensor.ABS_PRESSURE | Sensor.GPS
                | Sensor.VISION_POSITION | Sensor.Z_ALTITUDE_CONTROL
                | Sensor.XY_POSITION_CONTROL | Sensor.MOTOR_OUTPUTS | Sensor.AHRS
                | Sensor.BATTERY)
_CONTROL = int(Sensor.XY_POSITION_CONTROL | Sensor.Z_ALTITUDE_CONTROL)
# As recorded from ArduCopter SITL (present, enabled, health), the controllers apart.
_COPTER_SENSORS = SensorBits(present=0x5371FC2F, enabled=0x5361FC2F & ~_CONTROL,
                             healthy=0x4751FC2F & ~_CONTROL, control=_CONTROL,
                             position=Sensor.GPS, armed_healthy=Sensor.AHRS)


def _px4(takeoff_alt_m: float, speed_mps: float) -> Personality:
    return Personality(
        name="px4", autopilot=MavAutopilot.PX4, modes=PX4_MODES,
        mode_of={Behaviour.HOLD: Px4Mode.AUTO_LOITER, Behaviour.LAND: Px4Mode.AUTO_LAND,
                 Behaviour.RTL: Px4Mode.AUTO_RTL, Behaviour.TAKEOFF: Px4Mode.AUTO_TAKEOFF,
                 Behaviour.POSITION: Px4Mode.OFFBOARD},
        boot_mode=Px4Mode.AUTO_LOITER,
        base_flags=ModeFlag.CUSTOM_MODE_ENABLED, guided_flag_modes=frozenset(),
        guided_flag_quirks=False, active_only_in_flight=False, extra_heartbeat_on_arm=True,
        sensors=SensorBits(present=_PX4_SENSORS | Sensor.PREARM_CHECK,
                           enabled=_PX4_SENSORS | Sensor.PREARM_CHECK, healthy=_PX4_SENSORS,
                           position=Sensor.GPS | Sensor.VISION_POSITION),
        vtol_state=0,
        # MISSION_FLOAT|PARAM_FLOAT|MISSION_INT|COMMAND_INT|PARAM_ENCODE_BYTEWISE|
        # SET_POSITION_TARGET_LOCAL_NED|SET_POSITION_TARGET_GLOBAL_INT|MAVLINK2
        capabilities=0x1 | 0x2 | 0x4 | 0x8 | 0x10 | 0x80 | 0x100 | 0x2000,
        flight_sw_version=(1 << 24) | (15 << 16) | (0 << 8) | 255,
        flight_custom_version=b"fakepx4\0", uid2=b"",
        params=px4_params(takeoff_alt_m, speed_mps), param_bytewise=True,
        echo_index_on_named_read=False,
        stream_rates_hz=STREAM_RATES_HZ, streams_unprompted=True,
        home_lat_deg=47.397742, home_lon_deg=8.545594, home_alt_m=488.0,
        land_speed_mps=0.7, takeoff_speed_mps=1.2,
        disarm=DisarmRule(preflight_param="COM_DISARM_PRFLT",
                          after_land_param="COM_DISARM_LAND"),
        battery=BatteryRule("BAT_CRIT_THR", "BAT_EMERGEN_THR"),
        slow_start=None,
        refused=MavResult.DENIED, unknown_mode_result=MavResult.DENIED,
        unknown_mode_text="Unknown mode 0x{mode:08x}",
        arm_text="Armed by external command", origin_on_arm=False, disarm_notice_param=None,
        frames={Frame.LOCAL_NED: FrameRule(),
                Frame.BODY_NED: FrameRule(offset=True, body_position=True, body_velocity=True)},
        offboard=True, position_mode_clears_target=False, faces_travel_without_yaw=False,
        hold_faces_travel=True, takeoff_is_a_mode=True, reposition_behaviour=Behaviour.HOLD,
    )


def _copter(takeoff_alt_m: float, speed_mps: float) -> Personality:
    return Personality(
        name="ardupilot", autopilot=MavAutopilot.ARDUPILOTMEGA, modes=COPTER_MODES,
        mode_of={Behaviour.HOLD: CopterMode.BRAKE, Behaviour.LAND: CopterMode.LAND,
                 Behaviour.RTL: CopterMode.RTL, Behaviour.TAKEOFF: CopterMode.GUIDED,
                 Behaviour.POSITION: CopterMode.GUIDED},
        boot_mode=CopterMode.STABILIZE,
        base_flags=(ModeFlag.CUSTOM_MODE_ENABLED | ModeFlag.STABILIZE_ENABLED
                    | ModeFlag.MANUAL_INPUT_ENABLED),
        guided_flag_modes=_COPTER_GUIDED_FLAG_MODES, guided_flag_quirks=True,
        active_only_in_flight=True, extra_heartbeat_on_arm=False, sensors=_COPTER_SENSORS,
        vtol_state=3,
        # As recorded (0xFBEF) without FTP (0x20): no MAVLink FTP server here.
        capabilities=0xFBEF & ~0x20,
        flight_sw_version=0x04070000,
        flight_custom_version=b"f6e2bfd1", uid2=b"3d1219c7c4c5404aa\0",
        params=copter_params(takeoff_alt_m, speed_mps), param_bytewise=False,
        echo_index_on_named_read=True,
        stream_rates_hz=STREAM_RATES_HZ, streams_unprompted=False,
        home_lat_deg=-35.363261, home_lon_deg=149.165230, home_alt_m=584.09,
        land_speed_mps=0.5, takeoff_speed_mps=1.2,
        disarm=DisarmRule(preflight_param="DISARM_DELAY", after_land_s=0.5),
        battery=BatteryRule("BATT_LOW_VOLT", "BATT_CRT_VOLT", in_volts=True, rtl_floor=0.10,
                            land_floor=0.05),
        slow_start=SlowStart(),
        refused=MavResult.FAILED, unknown_mode_result=MavResult.FAILED,
        unknown_mode_text="No such mode {mode}",
        arm_text="Arming motors", origin_on_arm=True, disarm_notice_param="MOT_THST_HOVER",
        frames={Frame.LOCAL_NED: FrameRule(), Frame.LOCAL_OFFSET_NED: FrameRule(offset=True),
                Frame.BODY_NED: FrameRule(offset=True, body_velocity=True),
                Frame.BODY_OFFSET_NED: FrameRule(offset=True, body_position=True,
                                                 body_velocity=True)},
        offboard=False, position_mode_clears_target=True, faces_travel_without_yaw=True,
        hold_faces_travel=False, takeoff_is_a_mode=False,
        reposition_behaviour=Behaviour.POSITION,
        versions_text=("ArduCopter V4.7.0-dev (f6e2bfd1)",
                       "3d1219c7c4c5404aaa1f6d2a48adfda4", "Frame: QUAD/PLUS"),
    )


_BUILDERS = {"px4": _px4, "ardupilot": _copter}


def build(name: str, takeoff_alt_m: float, speed_mps: float) -> Personality:
    """The personality called `name` (px4 or ardupilot) with mission-derived defaults."""
    make = _BUILDERS.get(name)
    if make is None:
        raise ValueError(f"unknown personality {name!r} (px4 or ardupilot)")
    return make(takeoff_alt_m, speed_mps)
