"""The vehicle state machine: modes, arming, take-off, landing, setpoints, failsafes, params.

Pure: no sockets, no clocks. The shell hands in typed inbound messages with the link they came
on and the wall time (`handle`), advances simulated time (`step`), and drains `outbox`, a list
of (link or None for all links, Msg). Link failsafes run on the wall time passed in; the
vehicle (take-off, landing, disarm delays, battery) runs on simulated time.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

from fake_autopilot import personality as pers
from fake_autopilot.config import AutopilotConfig
from fake_autopilot.personality import Behaviour, ParamType
from fake_autopilot.physics import Battery, Guidance, Kinematics, Limits, wrap_pi
from fake_autopilot.protocol import (
    STREAM_IDS,
    TYPE_MASK,
    Accepted,
    Cmd,
    Command,
    GpsGlobalOrigin,
    Heartbeat,
    Inbound,
    Landed,
    MissionClearAll,
    MissionCount,
    MissionRequestList,
    Msg,
    Other,
    ParamRequestList,
    ParamRequestRead,
    ParamSet,
    PositionTarget,
    RequestDataStream,
    Result,
    SetMode,
    Severity,
)
from fake_autopilot.telemetry import (
    DATA_STREAM_GROUPS,
    Streams,
    euler_to_quaternion,
    global_to_ned,
    ned_to_global,
)
from rf_world.geometry import FloorPlanGeometry
from rf_world.mission import Mission

__all__ = ["Autopilot", "SYSID", "COMPID", "FORCE_MAGIC"]

SYSID = 1
COMPID = 1
FORCE_MAGIC = 21196
ABSURD_M = 1e4

# The recorded ArduCopter slow start (sim seconds since boot), used with --slow-ekf.
SLOW_BOOT_S = 2.0
SLOW_ORIGIN_S = 20.0
SLOW_ARMABLE_MANUAL_S = 23.6
SLOW_GPS_S = 41.6

_INT_RANGE = {ParamType.UINT8: (0, 255), ParamType.INT8: (-128, 127),
              ParamType.UINT16: (0, 65535), ParamType.INT16: (-32768, 32767),
              ParamType.UINT32: (0, 2 ** 32 - 1), ParamType.INT32: (-(2 ** 31), 2 ** 31 - 1)}


@dataclass(frozen=True)
class Setpoint:
    """A position (m NED) or velocity (m/s NED) target, with an optional yaw (rad)."""

    kind: str  # "position" | "velocity"
    n: float = 0.0
    e: float = 0.0
    d: float = 0.0
    vn: float = 0.0
    ve: float = 0.0
    vd: float = 0.0
    yaw: float | None = None

    def differs(self, other: Setpoint | None) -> bool:
        if other is None or other.kind != self.kind:
            return True
        return (abs(self.n - other.n) + abs(self.e - other.e) + abs(self.d - other.d)
                + abs(self.vn - other.vn) + abs(self.ve - other.ve)
                + abs(self.vd - other.vd)) > 0.01


class Autopilot:
    """One simulated vehicle behind one personality."""

    def __init__(self, mission: Mission, config: AutopilotConfig) -> None:
        self.mission = mission
        self.config = config
        uav = mission.uav
        self.p = pers.build(config.personality, uav.altitude_m,
                            config.max_speed_mps or uav.speed_mps)
        self.geometry = FloorPlanGeometry(mission.floorplan)
        self.size_m = mission.floorplan.size_m
        self.ceiling_m = mission.floorplan.wall_height_m
        self.kin = Kinematics(self.geometry, uav.start, uav.radius_m, self.ceiling_m,
                              Limits(speed_h_mps=config.max_speed_mps or uav.speed_mps,
                                     speed_up_mps=self.p.takeoff_speed_mps,
                                     speed_down_mps=self.p.land_speed_mps))
        self.battery = Battery(config.battery_endurance_s, config.battery_start_pct)
        self.origin = (config.home_lat_deg if config.home_lat_deg is not None
                       else self.p.home_lat_deg,
                       config.home_lon_deg if config.home_lon_deg is not None
                       else self.p.home_lon_deg,
                       config.home_alt_m if config.home_alt_m is not None
                       else self.p.home_alt_m)
        self.params: dict[str, float] = {q.name: float(q.default) for q in self.p.params}
        self.param_types = {q.name: q.type for q in self.p.params}
        self.param_ro = {q.name for q in self.p.params if q.read_only}
        self.param_index = {q.name: i for i, q in enumerate(self.p.params)}
        self.streams = Streams(self.p.default_streams_hz if (
            self.p.name == "px4" or config.ardupilot_streams) else {})
        self.counters: Counter[str] = Counter()
        self.outbox: list[tuple[int | None, Msg]] = []
        self.heartbeat_now = False
        self._stale_guided_flag = False
        self._last_base_mode = 0
        self.sim_t = 0.0
        self.now_wall = 0.0
        self.reset_vehicle()

    def reset_vehicle(self) -> None:
        """Boot state (also used by reboot)."""
        self.mode = self.p.boot_mode
        self.armed = False
        self.phase = "ground"   # ground | takeoff | air | landing
        self.armed_at = 0.0
        self.touchdown_at: float | None = None
        self.took_off_since_arm = False
        self.home = (self.kin.n, self.kin.e, self.kin.d)
        self.hold = (self.kin.n, self.kin.e, self.kin.d)
        self.hold_yaw: float | None = None
        self.target: Setpoint | None = None          # offboard / guided target
        self.pending: Setpoint | None = None         # ArduPilot: received during take-off
        self.takeoff_point = (0.0, 0.0, 0.0)
        self.rtl_blocked_since: float | None = None
        self.blocked_latched = False
        self.stream_start_wall: float | None = None
        self.last_sp_wall: float | None = None
        self.offboard_failsafe_since: float | None = None
        self.companion_hb_wall: float | None = None
        self.companion_failsafe = False
        self.battery_stage = 0
        self.speed_override: float | None = None
        self._text_last: dict[str, float] = {}
        self.mission_started = False

    # ==== derived state ===================================================================
    @property
    def behaviour(self) -> Behaviour:
        return self.p.behaviour(self.mode) or Behaviour.HOLD

    @property
    def flying(self) -> bool:
        return self.phase != "ground"

    @property
    def wall_hits(self) -> int:
        return int(self.params["FAKE_WALL_HITS"])

    def _slow(self) -> bool:
        return self.config.slow_ekf and self.p.name == "ardupilot"

    @property
    def booting(self) -> bool:
        return self._slow() and self.sim_t < SLOW_BOOT_S

    @property
    def home_set(self) -> bool:
        return not self._slow() or self.sim_t >= SLOW_ORIGIN_S

    @property
    def position_ok(self) -> bool:
        return not self._slow() or self.sim_t >= SLOW_GPS_S

    def armable(self) -> bool:
        """The pre-arm checks, without side effects (drives SYS_STATUS PREARM_CHECK)."""
        return self._prearm_failure() is None

    def _prearm_failure(self) -> str | None:
        if self.booting:
            return "Arm: System not initialised"
        if self._slow():
            need_pos = self.behaviour in (Behaviour.POSITION, Behaviour.RTL, Behaviour.HOLD,
                                          Behaviour.LAND)
            if need_pos and not self.position_ok:
                return "Arm: Need Position Estimate"
            if not need_pos and self.sim_t < SLOW_ARMABLE_MANUAL_S:
                return "Arm: Need Position Estimate"
        if self._battery_low_for_arming():
            return "Arm: Battery below failsafe level"
        if self.p.name == "px4" and self.behaviour == Behaviour.POSITION and not (
                self._offboard_stream_ok()):
            return "Arming denied: no offboard setpoints"
        return None

    def _battery_low_for_arming(self) -> bool:
        return self.battery.fraction <= self._battery_thresholds()[0]

    def _battery_thresholds(self) -> tuple[float, float]:
        """(fraction that triggers RTL, fraction that triggers LAND)."""
        if self.p.name == "px4":
            return self.params["BAT_CRIT_THR"], self.params["BAT_EMERGEN_THR"]
        span = self.battery.FULL_V - self.battery.EMPTY_V
        low = (self.params["BATT_LOW_VOLT"] - self.battery.EMPTY_V) / span
        crit = (self.params["BATT_CRT_VOLT"] - self.battery.EMPTY_V) / span
        return max(low, 0.10), max(crit, 0.05)

    def landed_state(self) -> int:
        return {"ground": Landed.ON_GROUND, "takeoff": Landed.TAKEOFF,
                "landing": Landed.LANDING}.get(self.phase, Landed.IN_AIR)

    def plan_pose(self) -> tuple[float, float, float, float]:
        """Ground truth in the plan frame: x, y, z (m) and heading (deg from north)."""
        x, y = self.kin.plan_xy()
        return x, y, self.kin.altitude_m, self.kin.heading_deg

    # ==== output helpers ==================================================================
    def _send(self, msg_name: str, link: int | None = None, /, **fields: object) -> None:
        self.outbox.append((link, Msg(msg_name, fields)))

    def text(self, severity: int, text: str, *, key: str | None = None,
             every_s: float = 0.0) -> None:
        """STATUSTEXT to every link; `key`/`every_s` rate-limit repeats (wall seconds)."""
        if key is not None:
            last = self._text_last.get(key)
            if last is not None and self.now_wall - last < every_s:
                return
            self._text_last[key] = self.now_wall
        self._send("STATUSTEXT", severity=int(severity), text=text[:50])

    def _ack(self, c: Command, link: int, result: int) -> None:
        self._send("COMMAND_ACK", link, command=c.command, result=int(result), progress=0,
                   result_param2=0, target_system=c.src_system,
                   target_component=c.src_component)

    def _set_param_internal(self, name: str, value: float) -> None:
        self.params[name] = float(value)

    def _count(self, what: str) -> None:
        self.counters[what] += 1

    # ==== inbound =========================================================================
    def handle(self, m: Inbound, link: int, now_wall: float) -> None:
        """Process one inbound message that arrived on `link` at wall time `now_wall`."""
        self.now_wall = now_wall
        if m.src_system == SYSID and m.src_component == COMPID:
            self._count("own_id_rejected")
            return
        target = getattr(m, "target_system", 0)
        if target not in (0, SYSID):
            self._count("other_system")
            return
        tcomp = getattr(m, "target_component", 0)
        if tcomp not in (0, COMPID):
            self._count("other_component")
            return
        self._count("rx_" + type(m).__name__)
        if isinstance(m, Heartbeat):
            if m.src_system == SYSID:
                self.companion_hb_wall = now_wall
                if self.companion_failsafe:
                    self.companion_failsafe = False
                    self.text(Severity.INFO, "Companion heartbeat regained")
        elif isinstance(m, Command):
            self._command(m, link)
        elif isinstance(m, SetMode):
            if m.base_mode & 1:
                result, _ = self.set_mode(m.custom_mode)
                self._count("set_mode_" + ("ok" if result == Result.ACCEPTED else "refused"))
        elif isinstance(m, PositionTarget):
            self._position_target(m)
        elif isinstance(m, ParamRequestRead):
            self._param_read(m, link)
        elif isinstance(m, ParamRequestList):
            self._param_list(link)
        elif isinstance(m, ParamSet):
            self._param_set(m, link)
        elif isinstance(m, MissionRequestList):
            self._send("MISSION_COUNT", link, target_system=m.src_system,
                       target_component=m.src_component, count=0, mission_type=m.mission_type)
        elif isinstance(m, MissionCount):
            self._send("MISSION_ACK", link, target_system=m.src_system,
                       target_component=m.src_component, type=0 if m.count == 0 else 3,
                       mission_type=m.mission_type)
        elif isinstance(m, MissionClearAll):
            self._send("MISSION_ACK", link, target_system=m.src_system,
                       target_component=m.src_component, type=0, mission_type=m.mission_type)
        elif isinstance(m, GpsGlobalOrigin):
            lat, lon, alt = m.latitude * 1e-7, m.longitude * 1e-7, m.altitude * 1e-3
            if abs(lat) <= 89.0 and abs(lon) <= 180.0 and -1000.0 <= alt <= 10000.0:
                self.origin = (lat, lon, alt)
                self._send("GPS_GLOBAL_ORIGIN", None, **self._origin_fields())
            else:
                self._count("origin_refused")
        elif isinstance(m, RequestDataStream):
            groups = (tuple(DATA_STREAM_GROUPS) if m.stream_id == 0
                      else (m.stream_id,))
            for g in groups:
                for mid in DATA_STREAM_GROUPS.get(g, ()):
                    self.streams.set_rate_hz(link, mid, m.rate_hz if m.start else 0)
        elif isinstance(m, Accepted | Other):
            pass

    # ==== commands ========================================================================
    def _command(self, c: Command, link: int) -> None:
        after: list[Msg] = []
        try:
            result = self._dispatch(c, link, after)
        except (ValueError, OverflowError):
            result = Result.DENIED
        self._ack(c, link, result)
        for msg in after:
            self.outbox.append((link, msg))
        self._count(f"cmd_{c.command}_{int(result)}")

    def _dispatch(self, c: Command, link: int, after: list[Msg]) -> int:
        p = c.params
        cmd = c.command
        if cmd == Cmd.COMPONENT_ARM_DISARM:
            force = abs(p[1] - FORCE_MAGIC) < 0.5
            return self.arm(force) if p[0] >= 0.5 else self.disarm(force)
        if cmd == Cmd.DO_SET_MODE:
            if not int(p[0]) & 1:
                return Result.DENIED
            custom = (int(p[1]) << 16 | int(p[2]) << 24) if self.p.name == "px4" else int(p[1])
            return self.set_mode(custom)[0]
        if cmd == Cmd.NAV_TAKEOFF:
            return self.takeoff(p[6])
        if cmd == Cmd.NAV_LAND:
            return self._mode_command(Behaviour.LAND)
        if cmd == Cmd.NAV_RETURN_TO_LAUNCH:
            return self._mode_command(Behaviour.RTL)
        if cmd == Cmd.NAV_LOITER_UNLIM:
            return self._mode_command(Behaviour.HOLD)
        if cmd == Cmd.DO_REPOSITION:
            return self.reposition(c)
        if cmd == Cmd.CONDITION_YAW:
            return self.condition_yaw(p[0], p[2], p[3])
        if cmd == Cmd.DO_CHANGE_SPEED:
            if math.isfinite(p[1]) and 0 < p[1] <= 20:
                self.speed_override = p[1]
                return Result.ACCEPTED
            return Result.DENIED
        if cmd == Cmd.DO_SET_HOME:
            if p[0] >= 0.5:
                self.home = (self.kin.n, self.kin.e, self.kin.d)
            else:
                if not (math.isfinite(p[4]) and math.isfinite(p[5])):
                    return Result.DENIED
                lat, lon = (p[4] * 1e-7, p[5] * 1e-7) if c.is_int else (p[4], p[5])
                n, e = global_to_ned(self.origin[0], self.origin[1], lat, lon)
                x, y = self.kin.plan_xy(n, e)
                if not (0 <= x <= self.size_m[0] and 0 <= y <= self.size_m[1]):
                    self.text(Severity.WARNING, "Home refused: outside the building")
                    return self._failed()
                self.home = (n, e, 0.0)
            after.append(self._home_msg())
            return Result.ACCEPTED
        if cmd == Cmd.PREFLIGHT_REBOOT_SHUTDOWN:
            if int(p[0]) == 1:
                if self.armed:
                    return Result.DENIED
                self.reset_vehicle()
                self.heartbeat_now = True
                self.text(Severity.INFO, "Rebooting (simulated)")
            return Result.ACCEPTED
        if cmd == Cmd.MISSION_START:
            self.text(Severity.WARNING, "No mission loaded")
            return Result.DENIED if self.p.name == "px4" else Result.FAILED
        if cmd in (Cmd.SET_MESSAGE_INTERVAL, Cmd.GET_MESSAGE_INTERVAL, Cmd.REQUEST_MESSAGE) and (
                not 0 <= p[0] <= 65535):
            return Result.DENIED
        if cmd == Cmd.SET_MESSAGE_INTERVAL:
            mid = int(p[0])
            if not (math.isfinite(p[1]) and -1 <= p[1] <= 2**31 - 1):
                return Result.DENIED
            if mid != 0:
                self.streams.set_interval_us(link, mid, p[1])
            return Result.ACCEPTED
        if cmd == Cmd.GET_MESSAGE_INTERVAL:
            mid = int(p[0])
            self._send("MESSAGE_INTERVAL", link, message_id=mid,
                       interval_us=self.streams.interval_us(link, mid))
            return Result.ACCEPTED
        if cmd == Cmd.REQUEST_MESSAGE:
            return self._request_message(int(p[0]), after)
        if cmd == Cmd.REQUEST_AUTOPILOT_CAPABILITIES:
            after.append(self.autopilot_version())
            return Result.ACCEPTED
        return Result.UNSUPPORTED

    def _request_message(self, mid: int, after: list[Msg]) -> int:
        if mid == 148:
            after.append(self.autopilot_version())
            return Result.ACCEPTED
        if mid == 242:
            if self.home_set:
                after.append(self._home_msg())
            return Result.ACCEPTED   # as recorded: ACCEPTED but silent until home exists
        if mid == 49:
            if self.home_set:
                after.append(Msg("GPS_GLOBAL_ORIGIN", self._origin_fields()))
            return Result.ACCEPTED
        if mid in STREAM_IDS and mid not in (0, 148):
            msg = self.build(mid)
            if msg is not None:
                after.append(msg)
            return Result.ACCEPTED
        if mid == 0:
            after.append(self.heartbeat())
            return Result.ACCEPTED
        return Result.UNSUPPORTED

    # ---- modes --------------------------------------------------------------------------
    def _failed(self) -> int:
        """The result for a refused command (PX4 DENIED; ArduPilot FAILED, as recorded)."""
        return Result.DENIED if self.p.name == "px4" else Result.FAILED

    def _mode_command(self, behaviour: Behaviour) -> int:
        return self.set_mode(self.p.mode_of[behaviour])[0]

    def set_mode(self, custom: int) -> tuple[int, str]:
        """Switch to `custom` (the personality's number). Returns (MAV_RESULT, reason)."""
        behaviour = self.p.behaviour(custom)
        if behaviour is None:
            if self.p.name == "ardupilot":
                self.text(Severity.WARNING, f"No such mode {custom}")
                return Result.FAILED, "no such mode"
            self.text(Severity.WARNING, f"Unknown mode 0x{custom:08x}")
            return Result.DENIED, "no such mode"
        if behaviour == Behaviour.MISSION:
            self.text(Severity.WARNING, "Mode change failed: no mission")
            return self._failed(), "no mission"
        if (behaviour == Behaviour.POSITION and self.p.name == "px4"
                and not self._offboard_stream_ok()):
            self.text(Severity.WARNING, "Offboard refused: no setpoint stream",
                      key="offboard_refused", every_s=0.5)
            return Result.TEMPORARILY_REJECTED, "no setpoint stream"
        if self._slow() and behaviour in (Behaviour.RTL, Behaviour.LAND) and not (
                self.position_ok) and self.flying:
            return Result.FAILED, "no position estimate"
        changed = custom != self.mode
        if changed and self._last_base_mode & 8 and not self.p.base_mode(custom, False) & 8:
            self._stale_guided_flag = True
        self.mode = custom
        self.offboard_failsafe_since = None
        self._enter(behaviour)
        if changed:
            self.heartbeat_now = True
        return Result.ACCEPTED, ""

    def _enter(self, b: Behaviour) -> None:
        """Entry actions of a mode."""
        k = self.kin
        self.blocked_latched = False
        if b in (Behaviour.HOLD, Behaviour.MANUAL, Behaviour.READY, Behaviour.TAKEOFF):
            if self.phase in ("air", "landing"):
                self.phase = "air"
                self._hold_here()
            if b == Behaviour.TAKEOFF and self.armed and self.phase == "ground":
                self._start_takeoff(self.params.get("MIS_TAKEOFF_ALT", 1.5))
        elif b == Behaviour.POSITION:
            if self.p.name == "ardupilot":
                self.target = None   # GUIDED starts with no target: hold where it is
                if self.phase in ("air", "landing"):
                    self.phase = "air"
                    self._hold_here()
            elif self.phase == "landing":
                self.phase = "air"
        elif b == Behaviour.LAND:
            if self.phase in ("air", "takeoff"):
                self.phase = "landing"
                self.hold = (k.n, k.e, k.d)
        elif b == Behaviour.RTL and self.phase in ("air", "takeoff", "landing"):
            self.phase = "air"
            self.rtl_blocked_since = None

    def _hold_here(self) -> None:
        k = self.kin
        a = max(k.limits.accel_h_mps2, 0.1)
        sn = k.vn * abs(k.vn) / (2 * a)
        se = k.ve * abs(k.ve) / (2 * a)
        self.hold = (k.n + sn, k.e + se, k.d)
        self.hold_yaw = None

    # ---- arming -------------------------------------------------------------------------
    def arm(self, force: bool = False) -> int:
        if self.armed:
            return Result.ACCEPTED
        if not force:
            failure = self._prearm_failure()
            if failure is not None:
                self.text(Severity.CRITICAL, failure)
                return self._failed()
        self.armed = True
        self.armed_at = self.sim_t
        self.took_off_since_arm = False
        self.touchdown_at = None
        self.home = (self.kin.n, self.kin.e, self.kin.d)
        if self.p.name == "ardupilot":
            self.text(Severity.INFO, "Arming motors")
            self._send("GPS_GLOBAL_ORIGIN", None, **self._origin_fields())
            self.outbox.append((None, self._home_msg()))
        else:
            self.text(Severity.INFO, "Armed by external command")
            self.outbox.append((None, self._home_msg()))
        if self.p.extra_heartbeat_on_arm:
            self.heartbeat_now = True
        b = self.behaviour
        if b == Behaviour.TAKEOFF:
            self._start_takeoff(self.params.get("MIS_TAKEOFF_ALT", 1.5))
        elif b == Behaviour.POSITION and self.p.name == "px4":
            self._maybe_offboard_liftoff()
        return Result.ACCEPTED

    def disarm(self, force: bool = False, reason: str = "Disarming motors") -> int:
        if not self.armed:
            return Result.ACCEPTED
        if self.flying and not force:
            self.text(Severity.CRITICAL, "Disarm refused: vehicle flying")
            return self._failed()
        if self.flying:
            self.text(Severity.CRITICAL, "Disarmed in flight: vehicle dropped")
            self.kin.d = 0.0
            self.kin.vn = self.kin.ve = self.kin.vd = 0.0
        self.armed = False
        self.phase = "ground"
        self.text(Severity.INFO, reason)
        if self.p.name == "ardupilot":  # as recorded: a change notification at each disarm
            self.outbox.append((None, self._param_msg("MOT_THST_HOVER", 65535)))
        if self.p.extra_heartbeat_on_arm:
            self.heartbeat_now = True
        return Result.ACCEPTED

    # ---- take-off, reposition, yaw ------------------------------------------------------
    def takeoff(self, param7: float) -> int:
        if not self.armed:
            return self._failed()
        if self.flying:
            if self.p.name == "px4":
                self._hold_here()
                return Result.ACCEPTED
            return Result.FAILED
        if self.p.name == "ardupilot":
            if self.behaviour != Behaviour.POSITION:
                return Result.FAILED
            if not (math.isfinite(param7) and param7 > 0):
                alt = self.params["PILOT_TKOFF_ALT"] / 100.0 if self.params[
                    "PILOT_TKOFF_ALT"] > 0 else float("nan")
                if not math.isfinite(alt):
                    return Result.FAILED
            else:
                alt = param7
        else:
            alt = self.params["MIS_TAKEOFF_ALT"]
            if math.isfinite(param7):
                rel = param7 - self.origin[2]
                if rel > 0.2:
                    alt = rel
                else:
                    self.text(Severity.WARNING, "Takeoff alt below home, using MIS_TAKEOFF_ALT")
        if alt > self.ceiling_m - self.kin.radius_m:
            self.text(Severity.WARNING, f"Takeoff refused: {alt:.1f} m above the ceiling")
            return self._failed()
        if self.p.name == "px4":
            self.mode = self.p.mode_of[Behaviour.TAKEOFF]
            self.heartbeat_now = True
        self._start_takeoff(alt)
        return Result.ACCEPTED

    def _start_takeoff(self, alt: float) -> None:
        k = self.kin
        alt = max(0.3, min(alt, self.ceiling_m - k.radius_m))
        self.takeoff_point = (k.n, k.e, -alt)
        self.phase = "takeoff"
        self.took_off_since_arm = True
        self.pending = None
        self.blocked_latched = False

    def reposition(self, c: Command) -> int:
        p = c.params
        if not self.armed or not self.flying:
            return self._failed()
        k = self.kin
        lat_in, lon_in = p[4], p[5]
        if c.is_int:
            lat_in, lon_in = lat_in * 1e-7, lon_in * 1e-7
        if math.isfinite(lat_in) and math.isfinite(lon_in) and not (lat_in == 0 and lon_in == 0):
            n, e = global_to_ned(self.origin[0], self.origin[1], lat_in, lon_in)
        else:
            n, e = k.n, k.e
        if math.isfinite(p[6]):
            rel = c.is_int and c.frame in (3, 6)
            d = -(p[6] if rel else p[6] - self.origin[2])
        else:
            d = k.d
        sp = Setpoint("position", n, e, d, yaw=math.radians(p[3]) if math.isfinite(p[3])
                      else None)
        if not self._valid_position(sp):
            return self._failed()
        if self.p.name == "px4":
            self.mode = self.p.mode_of[Behaviour.HOLD]
            self.heartbeat_now = True
            self.phase = "air"
            self.hold = (n, e, d)
            self.hold_yaw = sp.yaw
        else:
            if self.mode != self.p.mode_of[Behaviour.POSITION]:
                self.mode = self.p.mode_of[Behaviour.POSITION]
                self.heartbeat_now = True
            self.phase = "air"
            self.target = sp
        self.blocked_latched = False
        return Result.ACCEPTED

    def condition_yaw(self, angle_deg: float, direction: float, relative: float) -> int:
        if not self.flying or not math.isfinite(angle_deg):
            return self._failed()
        yaw = math.radians(angle_deg)
        if relative >= 0.5:
            yaw = self.kin.yaw + (yaw if direction >= 0 else -yaw)
        yaw = wrap_pi(yaw)
        if self.behaviour == Behaviour.POSITION and self.target is not None:
            t = self.target
            self.target = Setpoint(t.kind, t.n, t.e, t.d, t.vn, t.ve, t.vd, yaw)
        else:
            self.hold_yaw = yaw
        return Result.ACCEPTED

    # ---- setpoints ----------------------------------------------------------------------
    def _refuse(self, why: str) -> None:
        self._count("setpoint_refused")
        self.params["FAKE_SP_REFUSED"] += 1
        self.text(Severity.WARNING, f"Setpoint refused: {why}", key="sp_" + why, every_s=1.0)

    def _valid_position(self, sp: Setpoint) -> bool:
        if not all(math.isfinite(v) and abs(v) < ABSURD_M for v in (sp.n, sp.e, sp.d)):
            self._refuse("NaN or absurd")
            return False
        x, y = self.kin.plan_xy(sp.n, sp.e)
        w, h = self.size_m
        if not (0.0 <= x <= w and 0.0 <= y <= h):
            self._refuse("outside the building")
            return False
        if not (-0.5 <= -sp.d <= self.ceiling_m):
            self._refuse("altitude outside floor..ceiling")
            return False
        return True

    def _position_target(self, m: PositionTarget) -> None:
        if m.frame not in self.p.position_frames:
            self._refuse(f"frame {m.frame} unsupported")
            return
        mask = m.type_mask
        pos_ignored = mask & TYPE_MASK.POS
        vel_ignored = mask & TYPE_MASK.VEL
        yaw = None if mask & TYPE_MASK.YAW else m.yaw
        if yaw is not None and not math.isfinite(yaw):
            self._refuse("NaN or absurd")
            return
        k = self.kin
        if pos_ignored == 0:
            x, y, z = m.x, m.y, m.z
            if not all(math.isfinite(v) and abs(v) < ABSURD_M for v in (x, y, z)):
                self._refuse("NaN or absurd")
                return
            if m.frame == 7 or (m.frame == 8 and self.p.name == "ardupilot"):
                x, y, z = k.n + x, k.e + y, k.d + z
            elif m.frame in (8, 9):
                cy, sy = math.cos(k.yaw), math.sin(k.yaw)
                x, y, z = k.n + x * cy - y * sy, k.e + x * sy + y * cy, k.d + z
            sp = Setpoint("position", x, y, z, yaw=yaw)
            if not self._valid_position(sp):
                return
        elif pos_ignored == TYPE_MASK.POS and vel_ignored == 0:
            vn, ve, vd = m.vx, m.vy, m.vz
            if not all(math.isfinite(v) and abs(v) <= 20 for v in (vn, ve, vd)):
                self._refuse("NaN or absurd")
                return
            if m.frame in (8, 9):
                cy, sy = math.cos(k.yaw), math.sin(k.yaw)
                vn, ve = vn * cy - ve * sy, vn * sy + ve * cy
            sp = Setpoint("velocity", vn=vn, ve=ve, vd=vd, yaw=yaw)
        else:
            self._refuse(f"type_mask {mask} unsupported")
            return
        self._count("setpoint_ok")
        now = self.now_wall
        if self.last_sp_wall is None or now - self.last_sp_wall > 0.5:
            self.stream_start_wall = now
        self.last_sp_wall = now
        if sp.differs(self.target if self.phase != "takeoff" else self.pending):
            self.blocked_latched = False
        if self.p.name == "ardupilot" and self.phase == "takeoff":
            self.pending = sp
            return
        self.target = sp
        if self.p.name == "px4" and self.behaviour == Behaviour.POSITION:
            self.offboard_failsafe_since = None
            self._maybe_offboard_liftoff()

    def _offboard_stream_ok(self) -> bool:
        """PX4: a setpoint stream at > 2 Hz for `offboard_warmup_s` (wall) is present."""
        if self.last_sp_wall is None or self.stream_start_wall is None:
            return False
        if self.now_wall - self.last_sp_wall > 0.5:
            return False
        return self.now_wall - self.stream_start_wall >= self.config.offboard_warmup_s - 1e-6

    def _maybe_offboard_liftoff(self) -> None:
        t = self.target
        if self.armed and self.phase == "ground" and t is not None and (
                (t.kind == "position" and t.d < -0.1) or (t.kind == "velocity" and t.vd < 0)):
            self.phase = "air"
            self.took_off_since_arm = True

    # ---- parameters ---------------------------------------------------------------------
    def _param_msg(self, name: str, index: int) -> Msg:
        ptype = self.param_types[name]
        return Msg("PARAM_VALUE", {
            "param_id": name, "param_value": self.p.encode_param(self.params[name], ptype),
            "param_type": ptype, "param_count": len(self.params), "param_index": index})

    def _param_read(self, m: ParamRequestRead, link: int) -> None:
        if m.param_index >= 0:
            names = list(self.params)
            if m.param_index < len(names):
                self.outbox.append((link, self._param_msg(names[m.param_index], m.param_index)))
            return
        name = m.param_id
        if name not in self.params:
            self._count("param_unknown")
            return   # as recorded: no reply at all
        index = 65535 if self.p.echo_index_on_named_read else self.param_index[name]
        self.outbox.append((link, self._param_msg(name, index)))

    def _param_list(self, link: int) -> None:
        for i, name in enumerate(self.params):
            self.outbox.append((link, self._param_msg(name, i)))
        for line in self.p.versions_text:
            self.text(Severity.INFO, line)

    def _param_set(self, m: ParamSet, link: int) -> None:
        name = m.param_id
        if name not in self.params:
            self._count("param_unknown")
            return
        ptype = self.param_types[name]
        value = self.p.decode_param(m.raw, m.param_type if m.param_type else ptype)
        if name not in self.param_ro and math.isfinite(value):
            if ptype != ParamType.REAL32:
                lo, hi = _INT_RANGE.get(ptype, (-(2 ** 31), 2 ** 31 - 1))
                value = float(max(lo, min(hi, int(value))))
            self.params[name] = value
            self._apply_param(name)
        index = 65535 if self.p.echo_index_on_named_read else self.param_index[name]
        self.outbox.append((None, self._param_msg(name, index)))

    def _apply_param(self, name: str) -> None:
        k = self.kin
        if name in ("MPC_XY_VEL_MAX", "MPC_XY_CRUISE"):
            k.limits = _replace(k.limits, speed_h_mps=max(0.1, self.params[name]))
        elif name == "WPNAV_SPEED":
            k.limits = _replace(k.limits, speed_h_mps=max(0.1, self.params[name] / 100))
        elif name == "MPC_LAND_SPEED":
            k.limits = _replace(k.limits, speed_down_mps=max(0.1, self.params[name]))
        elif name == "LAND_SPEED":
            k.limits = _replace(k.limits, speed_down_mps=max(0.1, self.params[name] / 100))

    # ==== simulated time ==================================================================
    def step(self, dt: float, now_wall: float) -> None:
        """Advance the vehicle by `dt` simulated seconds; `now_wall` drives link failsafes."""
        self.now_wall = now_wall
        self.sim_t += dt
        self._link_failsafes()
        self.battery.step(dt, self.armed, self.flying)
        self._battery_failsafe()
        g = self._guidance()
        res = self.kin.step(dt, g)
        if res.blocked and not self.blocked_latched:
            self.blocked_latched = True
            self.params["FAKE_WALL_HITS"] += 1
            x, y, _z, _h = self.plan_pose()
            self.text(Severity.WARNING, f"Wall: stopped at x={x:.2f} y={y:.2f}")
            self._send("NAMED_VALUE_INT", None, time_boot_ms=self.time_boot_ms,
                       name="WALLHITS", value=self.wall_hits)
        self._transitions(res.blocked)

    @property
    def time_boot_ms(self) -> int:
        return int(self.sim_t * 1000) & 0xFFFFFFFF

    def _guidance(self) -> Guidance:
        k = self.kin
        if self.phase == "ground":
            return Guidance("idle")
        speed = self.speed_override
        if self.phase == "takeoff":
            n, e, d = self.takeoff_point
            return Guidance("position", n, e, d, speed_h_mps=speed)
        if self.phase == "landing":
            n, e, _d = self.hold
            return Guidance("position", n, e, 0.5, speed_h_mps=speed)
        b = self.behaviour
        if b == Behaviour.POSITION and self.target is not None:
            t = self.target
            face = self.p.name == "ardupilot" and t.yaw is None
            if t.kind == "velocity":
                return Guidance("velocity", vn=t.vn, ve=t.ve, vd=t.vd, yaw_rad=t.yaw,
                                face_travel=face, speed_h_mps=speed)
            return Guidance("position", t.n, t.e, t.d, yaw_rad=t.yaw, face_travel=face,
                            speed_h_mps=speed)
        if b == Behaviour.RTL:
            hn, he, _hd = self.home
            return Guidance("position", hn, he, k.d, face_travel=True, speed_h_mps=speed)
        n, e, d = self.hold
        return Guidance("position", n, e, d, yaw_rad=self.hold_yaw, speed_h_mps=speed,
                        face_travel=self.hold_yaw is None and self.p.name == "px4"
                        and math.hypot(n - k.n, e - k.e) > 1.0)

    def _transitions(self, blocked: bool) -> None:
        k = self.kin
        if self.phase == "takeoff":
            if abs(k.d - self.takeoff_point[2]) < 0.1:
                self.phase = "air"
                self.hold = self.takeoff_point
                if self.p.name == "px4":
                    if self.behaviour == Behaviour.TAKEOFF:
                        self.mode = self.p.mode_of[Behaviour.HOLD]
                        self.heartbeat_now = True
                else:
                    n, e, d = self.takeoff_point
                    self.target = self.pending or Setpoint("position", n, e, d)
                    self.pending = None
        elif self.phase == "landing":
            if k.on_floor():
                self.phase = "ground"
                self.touchdown_at = self.sim_t
                self.text(Severity.INFO, "Landing detected")
        elif self.phase == "air" and self.behaviour == Behaviour.RTL:
            hn, he, _ = self.home
            if math.hypot(k.n - hn, k.e - he) < 0.3:
                self.phase = "landing"
                self.hold = (k.n, k.e, k.d)
            elif blocked:
                if self.rtl_blocked_since is None:
                    self.rtl_blocked_since = self.sim_t
                    self.text(Severity.WARNING, "RTL blocked by a wall")
                elif self.sim_t - self.rtl_blocked_since > 2.0:
                    self.text(Severity.WARNING, "RTL blocked: landing here")
                    self.phase = "landing"
                    self.hold = (k.n, k.e, k.d)
        # automatic disarm
        if self.armed and self.phase == "ground":
            if self.touchdown_at is not None:
                delay = (self.params["COM_DISARM_LAND"] if self.p.name == "px4"
                         else self.p.disarm_after_land_s)
                if self.sim_t - self.touchdown_at >= delay:
                    self.disarm()
            elif not self.took_off_since_arm:
                delay = (self.params["COM_DISARM_PRFLT"] if self.p.name == "px4"
                         else self.params["DISARM_DELAY"])
                if delay > 0 and self.sim_t - self.armed_at >= delay:
                    self.disarm()

    def _link_failsafes(self) -> None:
        now = self.now_wall
        cfg = self.config
        if (self.p.name == "px4" and self.armed and self.flying
                and self.behaviour == Behaviour.POSITION and self.last_sp_wall is not None
                and now - self.last_sp_wall > self.params["COM_OF_LOSS_T"]):
            self.mode = self.p.mode_of[Behaviour.HOLD]
            self.heartbeat_now = True
            self._enter(Behaviour.HOLD)
            self.offboard_failsafe_since = now
            self.text(Severity.CRITICAL, "Failsafe: offboard setpoints lost, holding")
        if (self.offboard_failsafe_since is not None and self.behaviour == Behaviour.HOLD
                and now - self.offboard_failsafe_since > cfg.offboard_loss_land_s):
            self.offboard_failsafe_since = None
            if self.flying:
                self.text(Severity.CRITICAL, "Failsafe: offboard still lost, landing")
                self.set_mode(self.p.mode_of[Behaviour.LAND])
        if (cfg.companion_loss_action != "off" and self.companion_hb_wall is not None
                and not self.companion_failsafe and self.armed and self.flying
                and now - self.companion_hb_wall > cfg.companion_timeout_s):
            self.companion_failsafe = True
            action = cfg.companion_loss_action
            self.text(Severity.CRITICAL, f"Failsafe: companion heartbeat lost, {action}")
            self.set_mode(self.p.mode_of[{"land": Behaviour.LAND, "rtl": Behaviour.RTL,
                                          "hold": Behaviour.HOLD}[action]])

    def _battery_failsafe(self) -> None:
        if not self.flying:
            return
        rtl_at, land_at = self._battery_thresholds()
        f = self.battery.fraction
        if f <= land_at and self.battery_stage < 2:
            self.battery_stage = 2
            self.text(Severity.CRITICAL, "Battery emergency: landing")
            self.set_mode(self.p.mode_of[Behaviour.LAND])
        elif f <= rtl_at and self.battery_stage < 1:
            self.battery_stage = 1
            self.text(Severity.CRITICAL, "Battery low: returning")
            self.set_mode(self.p.mode_of[Behaviour.RTL])

    # ==== telemetry =======================================================================
    def heartbeat(self) -> Msg:
        """The HEARTBEAT as of now (ArduPilot quirks as recorded: GUIDED_ENABLED is set while
        booting and in the first heartbeat after leaving a mode that had it)."""
        base = self.p.base_mode(self.mode, self.armed)
        if self.p.name == "ardupilot":
            if self.booting:
                base |= 8
            if self._stale_guided_flag:
                base |= 8
                self._stale_guided_flag = False
            self._last_base_mode = base
        return Msg("HEARTBEAT", {
            "type": 2, "autopilot": self.p.autopilot,
            "base_mode": base, "custom_mode": self.mode,
            "system_status": self.p.system_status(booting=self.booting, armed=self.armed,
                                                  flying=self.flying),
            "mavlink_version": 3})

    def autopilot_version(self) -> Msg:
        return Msg("AUTOPILOT_VERSION", {
            "capabilities": self.p.capabilities, "flight_sw_version": self.p.flight_sw_version,
            "middleware_sw_version": 0, "os_sw_version": 0, "board_version": 0,
            "flight_custom_version": list(self.p.flight_custom_version.ljust(8, b"\0")[:8]),
            "middleware_custom_version": [0] * 8, "os_custom_version": [0] * 8,
            "vendor_id": 0, "product_id": 0, "uid": 0,
            "uid2": list(self.p.uid2.ljust(18, b"\0")[:18])})

    def _origin_fields(self) -> dict[str, object]:
        return {"latitude": int(round(self.origin[0] * 1e7)),
                "longitude": int(round(self.origin[1] * 1e7)),
                "altitude": int(round(self.origin[2] * 1000)),
                "time_usec": int(self.sim_t * 1e6)}

    def _global(self, n: float, e: float) -> tuple[int, int]:
        lat, lon = ned_to_global(self.origin[0], self.origin[1], n, e)
        return int(round(lat * 1e7)), int(round(lon * 1e7))

    def _home_msg(self) -> Msg:
        hn, he, hd = self.home
        lat, lon = self._global(hn, he)
        return Msg("HOME_POSITION", {
            "latitude": lat, "longitude": lon, "altitude": int(round((self.origin[2] - hd)
                                                                     * 1000)),
            "x": hn, "y": he, "z": hd, "q": [1.0, 0.0, 0.0, 0.0],
            "approach_x": 0.0, "approach_y": 0.0, "approach_z": 0.0,
            "time_usec": int(self.sim_t * 1e6)})

    def build(self, mid: int) -> Msg | None:
        """The message with id `mid` as it would be streamed now (None: not available)."""
        k = self.kin
        ms = self.time_boot_ms
        if mid == 1:
            behaviour = self.behaviour
            present, enabled, health = self.p.sensors(
                position_ok=self.position_ok, armable=self.armable(), armed=self.armed,
                position_control=behaviour in (Behaviour.POSITION, Behaviour.RTL,
                                               Behaviour.LAND, Behaviour.HOLD))
            return Msg("SYS_STATUS", {
                "onboard_control_sensors_present": present,
                "onboard_control_sensors_enabled": enabled,
                "onboard_control_sensors_health": health, "load": 200,
                "voltage_battery": int(self.battery.voltage_v * 1000),
                "current_battery": int(self.battery.current_a * 100),
                "battery_remaining": self.battery.percent, "drop_rate_comm": 0,
                "errors_comm": 0, "errors_count1": 0, "errors_count2": 0, "errors_count3": 0,
                "errors_count4": 0})
        if mid == 24:
            lat, lon = self._global(k.n, k.e)
            return Msg("GPS_RAW_INT", {
                "time_usec": int(self.sim_t * 1e6), "fix_type": 3 if self.position_ok else 1,
                "lat": lat, "lon": lon, "alt": int((self.origin[2] - k.d) * 1000),
                "eph": 80, "epv": 120, "vel": int(math.hypot(k.vn, k.ve) * 100),
                "cog": int(math.degrees(math.atan2(k.ve, k.vn)) % 360 * 100),
                "satellites_visible": 12})
        if mid == 30:
            return Msg("ATTITUDE", {"time_boot_ms": ms, "roll": k.roll, "pitch": k.pitch,
                                    "yaw": k.yaw, "rollspeed": 0.0, "pitchspeed": 0.0,
                                    "yawspeed": k.yaw_rate})
        if mid == 31:
            return Msg("ATTITUDE_QUATERNION", {
                "time_boot_ms": ms, **dict(zip(("q1", "q2", "q3", "q4"),
                                               euler_to_quaternion(k.roll, k.pitch, k.yaw),
                                               strict=True)),
                "rollspeed": 0.0, "pitchspeed": 0.0, "yawspeed": k.yaw_rate,
                "repr_offset_q": [0.0, 0.0, 0.0, 0.0]})
        if mid == 32:
            if not self.position_ok:
                return None
            return Msg("LOCAL_POSITION_NED", {"time_boot_ms": ms, "x": k.n, "y": k.e,
                                              "z": k.d, "vx": k.vn, "vy": k.ve, "vz": k.vd})
        if mid == 33:
            lat, lon = self._global(k.n, k.e)
            return Msg("GLOBAL_POSITION_INT", {
                "time_boot_ms": ms, "lat": lat, "lon": lon,
                "alt": int(round((self.origin[2] - k.d) * 1000)),
                "relative_alt": int(round((self.home[2] - k.d) * 1000)),
                "vx": int(k.vn * 100), "vy": int(k.ve * 100), "vz": int(k.vd * 100),
                "hdg": int(k.heading_deg * 100) % 36000})
        if mid == 49:
            return Msg("GPS_GLOBAL_ORIGIN", self._origin_fields()) if self.home_set else None
        if mid == 74:
            return Msg("VFR_HUD", {
                "airspeed": math.hypot(k.vn, k.ve), "groundspeed": math.hypot(k.vn, k.ve),
                "heading": int(k.heading_deg) % 360, "throttle": 50 if self.flying else 0,
                "alt": self.origin[2] - k.d, "climb": -k.vd})
        if mid == 85:
            if self.behaviour != Behaviour.POSITION:
                return None
            t = self.target
            if t is None:
                return Msg("POSITION_TARGET_LOCAL_NED", {
                    "time_boot_ms": ms, "coordinate_frame": 1, "type_mask": 3079,
                    "x": 0.0, "y": 0.0, "z": 0.0, "vx": 0.0, "vy": 0.0, "vz": 0.0,
                    "afx": 0.0, "afy": 0.0, "afz": 0.0, "yaw": 0.0, "yaw_rate": 0.0})
            return Msg("POSITION_TARGET_LOCAL_NED", {
                "time_boot_ms": ms, "coordinate_frame": 1,
                "type_mask": 3576 if t.kind == "position" else 3559,
                "x": t.n, "y": t.e, "z": t.d, "vx": t.vn, "vy": t.ve, "vz": t.vd,
                "afx": 0.0, "afy": 0.0, "afz": 0.0, "yaw": 0.0, "yaw_rate": 0.0})
        if mid == 147:
            return Msg("BATTERY_STATUS", {
                "id": 0, "battery_function": 0, "type": 1, "temperature": 32767,
                "voltages": [int(self.battery.voltage_v * 1000)] + [65535] * 9,
                "current_battery": int(self.battery.current_a * 100),
                "current_consumed": int(self.battery.consumed_mah), "energy_consumed": -1,
                "battery_remaining": self.battery.percent})
        if mid == 193:
            return Msg("EKF_STATUS_REPORT", {
                "flags": 0x37F if self.position_ok else 0x7, "velocity_variance": 0.01,
                "pos_horiz_variance": 0.01, "pos_vert_variance": 0.01,
                "compass_variance": 0.01, "terrain_alt_variance": 0.0})
        if mid == 242:
            return self._home_msg() if self.home_set else None
        if mid == 245:
            return Msg("EXTENDED_SYS_STATE", {"vtol_state": self.p.vtol_state,
                                              "landed_state": int(self.landed_state())})
        return None


def _replace(limits: Limits, **changes: float) -> Limits:
    from dataclasses import replace
    return replace(limits, **changes)
