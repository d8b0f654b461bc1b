"""Message building: every outbound MAVLink message the autopilot composes, from the vehicle.

Each builder reads the vehicle through `VehicleView` (what it needs and nothing else) and returns
a `Msg` in wire units (degE7, mm, cm/s, cdeg). `build(view, msg_id)` gives a streamed message
as of now, or None where the real autopilot would not send it yet (no position estimate, no
home, no GUIDED target).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Protocol

from fake_autopilot.personality import POSITION_CONTROLLED, Behaviour, Personality
from fake_autopilot.physics import Battery, Kinematics
from fake_autopilot.protocol import (
    Command,
    MissionClearAll,
    MissionCount,
    MissionRequestList,
    Msg,
)
from fake_autopilot.setpoints import Setpoint, SetpointKind
from fake_autopilot.telemetry import euler_to_quaternion, ned_to_global
from sar_common.mav.ids import (
    MASK_POSITION,
    Frame,
    LandedState,
    MavResult,
    MavType,
    MsgId,
    TypeMask,
)
from sar_common.odometry import OdometryDrift

__all__ = ["BUILDERS", "VehicleView", "autopilot_version", "build", "command_ack",
           "gps_global_origin", "heartbeat", "home_position", "message_interval", "mission_ack",
           "mission_count", "wall_hits"]

MAVLINK_VERSION = 3
GPS_FIX_3D, GPS_NO_FIX = 3, 1
EKF_ALL_GOOD, EKF_ATTITUDE_ONLY = 0x37F, 0x7     # EKF_STATUS_FLAGS as ArduCopter reports them
MISSION_ACCEPTED, MISSION_NO_SPACE = 0, 3         # MAV_MISSION_RESULT
BATTERY_LIPO, TEMPERATURE_UNKNOWN, CELL_UNUSED = 1, 32767, 65535
# POSITION_TARGET_LOCAL_NED type_mask as ArduCopter reports it (yaw never given).
_MASK_NO_TARGET = TypeMask.POSITION | TypeMask.YAW | TypeMask.YAW_RATE           # 3079
_MASK_VELOCITY = (TypeMask.POSITION | TypeMask.VZ | TypeMask.ACCELERATION | TypeMask.YAW
                  | TypeMask.YAW_RATE)                                         # 3559


class VehicleView(Protocol):
    """What message building reads of the vehicle (`vehicle.Vehicle`)."""

    p: Personality
    kin: Kinematics
    battery: Battery
    origin: tuple[float, float, float]
    home: tuple[float, float, float]
    target: Setpoint | None
    odometry: OdometryDrift
    mode: int
    armed: bool
    sim_t: float

    @property
    def behaviour(self) -> Behaviour: ...
    @property
    def flying(self) -> bool: ...
    @property
    def booting(self) -> bool: ...
    @property
    def home_set(self) -> bool: ...
    @property
    def position_ok(self) -> bool: ...
    @property
    def time_boot_ms(self) -> int: ...
    @property
    def wall_hits(self) -> int: ...
    def armable(self) -> bool: ...
    def landed_state(self) -> LandedState: ...
    def heartbeat_base_mode(self) -> int: ...


# ---- messages of events ----------------------------------------------------------------
def heartbeat(v: VehicleView) -> Msg:
    """The HEARTBEAT as of now."""
    return Msg("HEARTBEAT", {
        "type": int(MavType.QUADROTOR), "autopilot": int(v.p.autopilot),
        "base_mode": int(v.heartbeat_base_mode()), "custom_mode": int(v.mode),
        "system_status": int(v.p.system_status(booting=v.booting, armed=v.armed,
                                               flying=v.flying)),
        "mavlink_version": MAVLINK_VERSION})


def autopilot_version(p: Personality) -> Msg:
    return Msg("AUTOPILOT_VERSION", {
        "capabilities": p.capabilities, "flight_sw_version": p.flight_sw_version,
        "middleware_sw_version": 0, "os_sw_version": 0, "board_version": 0,
        "flight_custom_version": list(p.flight_custom_version.ljust(8, b"\0")[:8]),
        "middleware_custom_version": [0] * 8, "os_custom_version": [0] * 8,
        "vendor_id": 0, "product_id": 0, "uid": 0,
        "uid2": list(p.uid2.ljust(18, b"\0")[:18])})


def command_ack(c: Command, result: MavResult) -> Msg:
    """The one COMMAND_ACK of a command, addressed to its sender."""
    return Msg("COMMAND_ACK", {"command": c.command, "result": int(result), "progress": 0,
                               "result_param2": 0, "target_system": c.src_system,
                               "target_component": c.src_component})


def message_interval(msg_id: int, interval_us: int) -> Msg:
    return Msg("MESSAGE_INTERVAL", {"message_id": msg_id, "interval_us": interval_us})


def mission_count(m: MissionRequestList) -> Msg:
    """No mission here: MISSION_COUNT 0."""
    return Msg("MISSION_COUNT", {"target_system": m.src_system,
                                 "target_component": m.src_component, "count": 0,
                                 "mission_type": m.mission_type})


def mission_ack(m: MissionCount | MissionClearAll) -> Msg:
    """Clearing, or an upload of nothing, is accepted; any real upload has no room."""
    full = isinstance(m, MissionCount) and m.count != 0
    return Msg("MISSION_ACK", {"target_system": m.src_system,
                               "target_component": m.src_component,
                               "type": MISSION_NO_SPACE if full else MISSION_ACCEPTED,
                               "mission_type": m.mission_type})


def wall_hits(v: VehicleView) -> Msg:
    """NAMED_VALUE_INT "WALLHITS": the running count of wall blocks."""
    return Msg("NAMED_VALUE_INT", {"time_boot_ms": v.time_boot_ms, "name": "WALLHITS",
                                   "value": v.wall_hits})


def _origin_fields(v: VehicleView) -> dict[str, object]:
    return {"latitude": int(round(v.origin[0] * 1e7)),
            "longitude": int(round(v.origin[1] * 1e7)),
            "altitude": int(round(v.origin[2] * 1000)),
            "time_usec": int(v.sim_t * 1e6)}


def gps_global_origin(v: VehicleView) -> Msg:
    return Msg("GPS_GLOBAL_ORIGIN", _origin_fields(v))


def _global(v: VehicleView, n: float, e: float) -> tuple[int, int]:
    lat, lon = ned_to_global(v.origin[0], v.origin[1], n, e)
    return int(round(lat * 1e7)), int(round(lon * 1e7))


def home_position(v: VehicleView) -> Msg:
    hn, he, hd = v.home
    lat, lon = _global(v, hn, he)
    return Msg("HOME_POSITION", {
        "latitude": lat, "longitude": lon,
        "altitude": int(round((v.origin[2] - hd) * 1000)),
        "x": hn, "y": he, "z": hd, "q": [1.0, 0.0, 0.0, 0.0],
        "approach_x": 0.0, "approach_y": 0.0, "approach_z": 0.0,
        "time_usec": int(v.sim_t * 1e6)})


# ---- streamed telemetry ----------------------------------------------------------------
def _sys_status(v: VehicleView) -> Msg:
    present, enabled, health = v.p.sensors.report(
        position_ok=v.position_ok, armable=v.armable(), armed=v.armed,
        position_control=v.behaviour in POSITION_CONTROLLED)
    b = v.battery
    return Msg("SYS_STATUS", {
        "onboard_control_sensors_present": present,
        "onboard_control_sensors_enabled": enabled,
        "onboard_control_sensors_health": health, "load": 200,
        "voltage_battery": int(b.voltage_v * 1000),
        "current_battery": int(b.current_a * 100),
        "battery_remaining": b.percent, "drop_rate_comm": 0,
        "errors_comm": 0, "errors_count1": 0, "errors_count2": 0, "errors_count3": 0,
        "errors_count4": 0})


def _gps_raw_int(v: VehicleView) -> Msg:
    k = v.kin
    lat, lon = _global(v, k.n, k.e)
    return Msg("GPS_RAW_INT", {
        "time_usec": int(v.sim_t * 1e6), "fix_type": GPS_FIX_3D if v.position_ok else GPS_NO_FIX,
        "lat": lat, "lon": lon, "alt": int((v.origin[2] - k.d) * 1000),
        "eph": 80, "epv": 120, "vel": int(math.hypot(k.vn, k.ve) * 100),
        "cog": int(math.degrees(math.atan2(k.ve, k.vn)) % 360 * 100),
        "satellites_visible": 12})


def _yaw_estimate(v: VehicleView) -> float:
    """The yaw the estimator reports (rad): the truth plus its drift (`--yaw-drift`)."""
    if v.odometry.yaw_error_rad == 0.0:
        return v.kin.yaw
    yaw = v.kin.yaw + v.odometry.yaw_error_rad
    return math.atan2(math.sin(yaw), math.cos(yaw))


def _attitude(v: VehicleView) -> Msg:
    k = v.kin
    return Msg("ATTITUDE", {"time_boot_ms": v.time_boot_ms, "roll": k.roll, "pitch": k.pitch,
                            "yaw": _yaw_estimate(v), "rollspeed": 0.0, "pitchspeed": 0.0,
                            "yawspeed": k.yaw_rate})


def _attitude_quaternion(v: VehicleView) -> Msg:
    k = v.kin
    q1, q2, q3, q4 = euler_to_quaternion(k.roll, k.pitch, _yaw_estimate(v))
    return Msg("ATTITUDE_QUATERNION", {
        "time_boot_ms": v.time_boot_ms, "q1": q1, "q2": q2, "q3": q3, "q4": q4,
        "rollspeed": 0.0, "pitchspeed": 0.0, "yawspeed": k.yaw_rate,
        "repr_offset_q": [0.0, 0.0, 0.0, 0.0]})


def _local_position_ned(v: VehicleView) -> Msg | None:
    if not v.position_ok:
        return None
    k = v.kin
    n, e = v.odometry.estimate(k.n, k.e)  # `--odometry-drift`: the estimate, not the truth
    c, s = math.cos(v.odometry.yaw_error_rad), math.sin(v.odometry.yaw_error_rad)
    return Msg("LOCAL_POSITION_NED", {"time_boot_ms": v.time_boot_ms, "x": n, "y": e,
                                      "z": k.d, "vx": c * k.vn - s * k.ve,
                                      "vy": s * k.vn + c * k.ve, "vz": k.vd})


def _global_position_int(v: VehicleView) -> Msg:
    k = v.kin
    lat, lon = _global(v, k.n, k.e)
    return Msg("GLOBAL_POSITION_INT", {
        "time_boot_ms": v.time_boot_ms, "lat": lat, "lon": lon,
        "alt": int(round((v.origin[2] - k.d) * 1000)),
        "relative_alt": int(round((v.home[2] - k.d) * 1000)),
        "vx": int(k.vn * 100), "vy": int(k.ve * 100), "vz": int(k.vd * 100),
        "hdg": int(k.heading_deg * 100) % 36000})


def _gps_global_origin(v: VehicleView) -> Msg | None:
    return gps_global_origin(v) if v.home_set else None


def _vfr_hud(v: VehicleView) -> Msg:
    k = v.kin
    return Msg("VFR_HUD", {
        "airspeed": math.hypot(k.vn, k.ve), "groundspeed": math.hypot(k.vn, k.ve),
        "heading": int(k.heading_deg) % 360, "throttle": 50 if v.flying else 0,
        "alt": v.origin[2] - k.d, "climb": -k.vd})


def _position_target_local_ned(v: VehicleView) -> Msg | None:
    """The GUIDED target as ArduCopter reports it (yaw 0, only in the position mode)."""
    if v.behaviour != Behaviour.POSITION:
        return None
    t = v.target
    fields: dict[str, object] = {"time_boot_ms": v.time_boot_ms,
                                 "coordinate_frame": int(Frame.LOCAL_NED),
                                 "afx": 0.0, "afy": 0.0, "afz": 0.0, "yaw": 0.0, "yaw_rate": 0.0}
    if t is None:
        fields.update(type_mask=int(_MASK_NO_TARGET), x=0.0, y=0.0, z=0.0, vx=0.0, vy=0.0,
                      vz=0.0)
    else:
        mask = MASK_POSITION if t.kind == SetpointKind.POSITION else _MASK_VELOCITY
        fields.update(type_mask=int(mask), x=t.n, y=t.e, z=t.d, vx=t.vn, vy=t.ve, vz=t.vd)
    return Msg("POSITION_TARGET_LOCAL_NED", fields)


def _battery_status(v: VehicleView) -> Msg:
    b = v.battery
    return Msg("BATTERY_STATUS", {
        "id": 0, "battery_function": 0, "type": BATTERY_LIPO,
        "temperature": TEMPERATURE_UNKNOWN,
        "voltages": [int(b.voltage_v * 1000)] + [CELL_UNUSED] * 9,
        "current_battery": int(b.current_a * 100),
        "current_consumed": int(b.consumed_mah), "energy_consumed": -1,
        "battery_remaining": b.percent})


def _ekf_status_report(v: VehicleView) -> Msg:
    return Msg("EKF_STATUS_REPORT", {
        "flags": EKF_ALL_GOOD if v.position_ok else EKF_ATTITUDE_ONLY,
        "velocity_variance": 0.01, "pos_horiz_variance": 0.01, "pos_vert_variance": 0.01,
        "compass_variance": 0.01, "terrain_alt_variance": 0.0})


def _home_position(v: VehicleView) -> Msg | None:
    return home_position(v) if v.home_set else None


def _extended_sys_state(v: VehicleView) -> Msg:
    return Msg("EXTENDED_SYS_STATE", {"vtol_state": v.p.vtol_state,
                                      "landed_state": int(v.landed_state())})


BUILDERS: dict[int, Callable[[VehicleView], Msg | None]] = {
    MsgId.SYS_STATUS: _sys_status,
    MsgId.GPS_RAW_INT: _gps_raw_int,
    MsgId.ATTITUDE: _attitude,
    MsgId.ATTITUDE_QUATERNION: _attitude_quaternion,
    MsgId.LOCAL_POSITION_NED: _local_position_ned,
    MsgId.GLOBAL_POSITION_INT: _global_position_int,
    MsgId.GPS_GLOBAL_ORIGIN: _gps_global_origin,
    MsgId.VFR_HUD: _vfr_hud,
    MsgId.POSITION_TARGET_LOCAL_NED: _position_target_local_ned,
    MsgId.BATTERY_STATUS: _battery_status,
    MsgId.EKF_STATUS_REPORT: _ekf_status_report,
    MsgId.HOME_POSITION: _home_position,
    MsgId.EXTENDED_SYS_STATE: _extended_sys_state,
}
"""Streamed messages by id (HEARTBEAT and AUTOPILOT_VERSION go out on their own terms)."""

def build(v: VehicleView, msg_id: int) -> Msg | None:
    """The message with id `msg_id` as it would be streamed now (None: not available)."""
    builder = BUILDERS.get(msg_id)
    return None if builder is None else builder(v)
