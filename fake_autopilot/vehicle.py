"""The vehicle state machine: modes, arming and pre-arm checks, take-off, landing, RTL, hold,
reposition, yaw, and the target it flies to. What it does on each physics step is `flight`.

Pure: no sockets, no clocks. Simulated time (`sim_t`) is advanced by the caller; the wall time
of the input being handled (`now_wall`, for link rules) is set with `at()`. Everything it says
goes into the `Outbox`. Where PX4 and ArduCopter differ, the personality's fields decide.
"""

from __future__ import annotations

import math
from collections import Counter
from enum import StrEnum

import numpy as np

from fake_autopilot import messages
from fake_autopilot.config import AutopilotConfig
from fake_autopilot.outbox import Outbox
from fake_autopilot.params import NO_INDEX, ParamStore
from fake_autopilot.personality import POSITION_CONTROLLED, Behaviour, Personality
from fake_autopilot.physics import Battery, Kinematics, Limits, wrap_pi
from fake_autopilot.protocol import Command, Severity
from fake_autopilot.setpoints import (
    Bounds,
    Setpoint,
    SetpointKind,
    SetpointRefused,
    SetpointStream,
)
from fake_autopilot.telemetry import global_to_ned
from rf_world.geometry import FloorPlanGeometry
from rf_world.mission import Mission
from sar_common.mav.ids import Frame, LandedState, MavResult, ModeFlag
from sar_common.odometry import OdometryDrift

__all__ = ["Phase", "Vehicle"]


class Phase(StrEnum):
    """Where the vehicle is in its flight, whatever the mode."""

    GROUND = "ground"
    TAKEOFF = "takeoff"
    AIR = "air"
    LANDING = "landing"


_LANDED = {Phase.GROUND: LandedState.ON_GROUND, Phase.TAKEOFF: LandedState.TAKEOFF,
           Phase.AIR: LandedState.IN_AIR, Phase.LANDING: LandedState.LANDING}


class Vehicle:
    """One simulated multirotor behind one personality."""

    def __init__(self, mission: Mission, config: AutopilotConfig, personality: Personality,
                 params: ParamStore, outbox: Outbox, counters: Counter[str]) -> None:
        self.config = config
        self.p = personality
        self.params = params
        self.out = outbox
        self.counters = counters
        uav, plan = mission.uav, mission.floorplan
        speed = config.max_speed_mps or uav.speed_mps
        self.size_m = plan.size_m
        self.ceiling_m = plan.wall_height_m
        self.bounds = Bounds(uav.start[0], uav.start[1], plan.size_m[0], plan.size_m[1],
                             plan.wall_height_m)
        self.kin = Kinematics(FloorPlanGeometry(plan), uav.start, uav.radius_m, self.ceiling_m,
                              Limits(speed_h_mps=speed,
                                     speed_up_mps=personality.takeoff_speed_mps,
                                     speed_down_mps=personality.land_speed_mps))
        self.battery = Battery(config.battery_endurance_s, config.battery_start_pct)
        self.battery_empty_in_air = False
        self.out_of_battery_in_air = 0
        """Times the battery ran empty while flying (must be 0; the stats line reports it)."""
        self.origin = (
            config.home_lat_deg if config.home_lat_deg is not None else personality.home_lat_deg,
            config.home_lon_deg if config.home_lon_deg is not None else personality.home_lon_deg,
            config.home_alt_m if config.home_alt_m is not None else personality.home_alt_m)
        """Geodetic origin of the local NED frame: lat, lon (deg), floor AMSL (m)."""
        self.slow_start = personality.slow_start if config.slow_ekf else None
        self.sim_t = 0.0
        self.now_wall = 0.0
        self._stale_guided_flag = False
        self._last_base_mode = 0
        self.reset()

    def reset(self) -> None:
        """Boot state (also used by reboot)."""
        k = self.kin
        self.mode = self.p.boot_mode
        self.armed = False
        self.phase = Phase.GROUND
        self.armed_at = 0.0
        self.touchdown_at: float | None = None
        self.took_off_since_arm = False
        self.home = (k.n, k.e, k.d)
        self.hold = (k.n, k.e, k.d)
        self.hold_yaw: float | None = None
        self.target: Setpoint | None = None        # offboard / guided target
        self.pending: Setpoint | None = None       # received during a GUIDED take-off
        self.takeoff_point = (0.0, 0.0, 0.0)
        self.rtl_blocked_since: float | None = None
        self.blocked_latched = False
        self.stream = SetpointStream()
        self.offboard_failsafe_since: float | None = None
        self.companion_hb_wall: float | None = None
        self.companion_failsafe = False
        self.battery_stage = 0
        self.speed_override: float | None = None
        self.flown_h_m = 0.0
        """Horizontal path length flown since boot (m; what the `--fault-*-after` faults
        count)."""
        c = self.config  # the estimator starts again at each boot, from the truth
        self.odometry = OdometryDrift(pct=c.odometry_drift_pct,
                                      yaw_deg_per_min=c.yaw_drift_deg_per_min,
                                      rng=np.random.default_rng(c.odometry_seed))
        self.out.forget_rate_limits()

    def at(self, now_wall: float) -> None:
        """The wall time of the input being handled now."""
        self.now_wall = now_wall
        self.out.now_wall = now_wall

    # ==== derived state ===================================================================
    @property
    def mode(self) -> int:
        """The personality's `custom_mode`."""
        return self._mode

    @mode.setter
    def mode(self, custom: int) -> None:
        self._mode = custom
        self._behaviour = self.p.behaviour(custom) or Behaviour.HOLD

    @property
    def behaviour(self) -> Behaviour:
        """What the mode makes the vehicle do (an unknown mode holds)."""
        return self._behaviour

    @property
    def flying(self) -> bool:
        return self.phase != Phase.GROUND

    @property
    def booting(self) -> bool:
        return self.slow_start is not None and self.sim_t < self.slow_start.boot_s

    @property
    def home_set(self) -> bool:
        return self.slow_start is None or self.sim_t >= self.slow_start.origin_s

    @property
    def position_ok(self) -> bool:
        return self.slow_start is None or self.sim_t >= self.slow_start.gps_s

    @property
    def time_boot_ms(self) -> int:
        return int(self.sim_t * 1000) & 0xFFFFFFFF

    @property
    def wall_hits(self) -> int:
        return int(self.params["FAKE_WALL_HITS"])

    def landed_state(self) -> LandedState:
        return _LANDED[self.phase]

    def plan_pose(self) -> tuple[float, float, float, float]:
        """Ground truth in the plan frame: x, y, z (m) and heading (deg from north)."""
        x, y = self.kin.plan_xy()
        return x, y, self.kin.altitude_m, self.kin.heading_deg

    def armable(self) -> bool:
        """The pre-arm checks, without side effects (drives SYS_STATUS PREARM_CHECK)."""
        return self.prearm_failure() is None

    def prearm_failure(self) -> str | None:
        """Why arming would be refused now (None: it would not)."""
        if self.booting:
            return "Arm: System not initialised"
        slow = self.slow_start
        if slow is not None:
            need_position = self.behaviour in POSITION_CONTROLLED
            if need_position and not self.position_ok:
                return "Arm: Need Position Estimate"
            if not need_position and self.sim_t < slow.armable_manual_s:
                return "Arm: Need Position Estimate"
        if self.battery.fraction <= self.p.battery.thresholds(self.params, self.battery)[0]:
            return "Arm: Battery below failsafe level"
        if self.p.offboard and self.behaviour == Behaviour.POSITION and not (
                self.offboard_stream_ok()):
            return "Arming denied: no offboard setpoints"
        return None

    def heartbeat_base_mode(self) -> int:
        """base_mode for the next HEARTBEAT, with ArduCopter's recorded GUIDED_ENABLED quirks:
        set while booting and in the first heartbeat after leaving a mode that had it."""
        base = self.p.base_mode(self.mode, self.armed)
        if self.p.guided_flag_quirks:
            if self.booting or self._stale_guided_flag:
                base |= ModeFlag.GUIDED_ENABLED
                self._stale_guided_flag = False
            self._last_base_mode = base
        return base

    # ==== modes ===========================================================================
    def set_mode(self, custom: int) -> MavResult:
        """Switch to `custom` (the personality's number), with its entry actions."""
        behaviour = self.p.behaviour(custom)
        if behaviour is None:
            self.out.text(Severity.WARNING, self.p.unknown_mode_text.format(mode=custom))
            return self.p.unknown_mode_result
        if behaviour == Behaviour.MISSION:
            self.out.text(Severity.WARNING, "Mode change failed: no mission")
            return self.p.refused
        if behaviour == Behaviour.POSITION and self.p.offboard and not self.offboard_stream_ok():
            self.out.text(Severity.WARNING, "Offboard refused: no setpoint stream",
                          key="offboard_refused", every_s=0.5)
            return MavResult.TEMPORARILY_REJECTED
        if (self.slow_start is not None and behaviour in (Behaviour.RTL, Behaviour.LAND)
                and not self.position_ok and self.flying):
            return MavResult.FAILED
        changed = custom != self.mode
        if (changed and self._last_base_mode & ModeFlag.GUIDED_ENABLED
                and not self.p.base_mode(custom, False) & ModeFlag.GUIDED_ENABLED):
            self._stale_guided_flag = True
        self.mode = custom
        self.offboard_failsafe_since = None
        self.enter(behaviour)
        if changed:
            self.out.heartbeat_now = True
        return MavResult.ACCEPTED

    def mode_command(self, behaviour: Behaviour) -> MavResult:
        """NAV_LAND, NAV_RETURN_TO_LAUNCH, NAV_LOITER_UNLIM: the personality's mode for it."""
        return self.set_mode(self.p.mode_of[behaviour])

    def switch(self, behaviour: Behaviour) -> None:
        """The vehicle changes mode by itself (take-off done, reposition, failsafe)."""
        self.mode = self.p.mode_of[behaviour]
        self.out.heartbeat_now = True

    def enter(self, b: Behaviour) -> None:
        """Entry actions of a mode."""
        k = self.kin
        self.blocked_latched = False
        if b in (Behaviour.HOLD, Behaviour.MANUAL, Behaviour.READY, Behaviour.TAKEOFF):
            if self.phase in (Phase.AIR, Phase.LANDING):
                self.phase = Phase.AIR
                self.hold_here()
            if b == Behaviour.TAKEOFF and self.armed and self.phase == Phase.GROUND:
                self._start_takeoff(self.params.get("MIS_TAKEOFF_ALT", 1.5))
        elif b == Behaviour.POSITION:
            if self.p.position_mode_clears_target:
                self.target = None
                if self.phase in (Phase.AIR, Phase.LANDING):
                    self.phase = Phase.AIR
                    self.hold_here()
            elif self.phase == Phase.LANDING:
                self.phase = Phase.AIR
        elif b == Behaviour.LAND:
            if self.phase in (Phase.AIR, Phase.TAKEOFF):
                self.phase = Phase.LANDING
                self.hold = (k.n, k.e, k.d)
        elif b == Behaviour.RTL and self.phase in (Phase.AIR, Phase.TAKEOFF, Phase.LANDING):
            self.phase = Phase.AIR
            self.rtl_blocked_since = None

    def hold_here(self) -> None:
        """Hold where the vehicle comes to rest from its current velocity."""
        k = self.kin
        a = max(k.limits.accel_h_mps2, 0.1)
        self.hold = (k.n + k.vn * abs(k.vn) / (2 * a), k.e + k.ve * abs(k.ve) / (2 * a), k.d)
        self.hold_yaw = None

    # ==== arming ==========================================================================
    def arm(self, force: bool = False) -> MavResult:
        if self.armed:
            return MavResult.ACCEPTED
        if not force:
            failure = self.prearm_failure()
            if failure is not None:
                self.out.text(Severity.CRITICAL, failure)
                return self.p.refused
        self.armed = True
        self.armed_at = self.sim_t
        self.took_off_since_arm = False
        self.touchdown_at = None
        self.home = (self.kin.n, self.kin.e, self.kin.d)
        self.out.text(Severity.INFO, self.p.arm_text)
        if self.p.origin_on_arm:
            self.out.send(messages.gps_global_origin(self))
        self.out.send(messages.home_position(self))
        if self.p.extra_heartbeat_on_arm:
            self.out.heartbeat_now = True
        b = self.behaviour
        if b == Behaviour.TAKEOFF:
            self._start_takeoff(self.params.get("MIS_TAKEOFF_ALT", 1.5))
        elif b == Behaviour.POSITION and self.p.offboard:
            self._maybe_offboard_liftoff()
        return MavResult.ACCEPTED

    def disarm(self, force: bool = False, reason: str = "Disarming motors") -> MavResult:
        if not self.armed:
            return MavResult.ACCEPTED
        if self.flying and not force:
            self.out.text(Severity.CRITICAL, "Disarm refused: vehicle flying")
            return self.p.refused
        if self.flying:
            self.out.text(Severity.CRITICAL, "Disarmed in flight: vehicle dropped")
            self.kin.d = 0.0
            self.kin.vn = self.kin.ve = self.kin.vd = 0.0
        self.armed = False
        self.phase = Phase.GROUND
        self.out.text(Severity.INFO, reason)
        if self.p.disarm_notice_param is not None:
            self.out.send(self.params.value_msg(self.p.disarm_notice_param, NO_INDEX))
        if self.p.extra_heartbeat_on_arm:
            self.out.heartbeat_now = True
        return MavResult.ACCEPTED

    # ==== take-off, reposition, yaw =======================================================
    def takeoff(self, param7: float) -> MavResult:
        """NAV_TAKEOFF; `param7` the altitude (PX4: AMSL or NaN; ArduPilot: relative)."""
        if not self.armed:
            return self.p.refused
        if self.flying:
            if self.p.takeoff_is_a_mode:
                self.hold_here()
                return MavResult.ACCEPTED
            return MavResult.FAILED
        alt = self._takeoff_altitude(param7)
        if alt is None:
            return MavResult.FAILED
        if alt > self.ceiling_m - self.kin.radius_m:
            self.out.text(Severity.WARNING, f"Takeoff refused: {alt:.1f} m above the ceiling")
            return self.p.refused
        if self.p.takeoff_is_a_mode:
            self.switch(Behaviour.TAKEOFF)
        self._start_takeoff(alt)
        return MavResult.ACCEPTED

    def _takeoff_altitude(self, param7: float) -> float | None:
        """Metres above the take-off point (None: refused)."""
        if self.p.takeoff_is_a_mode:
            alt = self.params["MIS_TAKEOFF_ALT"]
            if math.isfinite(param7):
                relative = param7 - self.origin[2]
                if relative > 0.2:
                    return relative
                self.out.text(Severity.WARNING, "Takeoff alt below home, using MIS_TAKEOFF_ALT")
            return alt
        if self.behaviour != Behaviour.POSITION:
            return None
        if math.isfinite(param7) and param7 > 0:
            return param7
        pilot_cm = self.params["PILOT_TKOFF_ALT"]
        return pilot_cm / 100.0 if pilot_cm > 0 else None

    def _start_takeoff(self, alt: float) -> None:
        k = self.kin
        alt = max(0.3, min(alt, self.ceiling_m - k.radius_m))
        self.takeoff_point = (k.n, k.e, -alt)
        self.phase = Phase.TAKEOFF
        self.took_off_since_arm = True
        self.pending = None
        self.blocked_latched = False

    def reposition(self, c: Command) -> MavResult:
        """DO_REPOSITION: fly to a point (lat/lon, altitude) and stay there."""
        p = c.params
        if not self.armed or not self.flying:
            return self.p.refused
        k = self.kin
        lat, lon = (p[4] * 1e-7, p[5] * 1e-7) if c.is_int else (p[4], p[5])
        if math.isfinite(lat) and math.isfinite(lon) and not (lat == 0 and lon == 0):
            n, e = global_to_ned(self.origin[0], self.origin[1], lat, lon)
        else:
            n, e = k.n, k.e
        if math.isfinite(p[6]):
            relative = c.is_int and c.frame in (Frame.GLOBAL_RELATIVE_ALT,
                                               Frame.GLOBAL_RELATIVE_ALT_INT)
            d = -(p[6] if relative else p[6] - self.origin[2])
        else:
            d = k.d
        yaw = math.radians(p[3]) if math.isfinite(p[3]) else None
        try:
            self.bounds.check(n, e, d)
        except SetpointRefused as refusal:
            self.refuse_setpoint(refusal.reason)
            return self.p.refused
        if self.p.reposition_behaviour == Behaviour.HOLD:
            self.switch(Behaviour.HOLD)
            self.phase = Phase.AIR
            self.hold = (n, e, d)
            self.hold_yaw = yaw
        else:
            if self.mode != self.p.mode_of[Behaviour.POSITION]:
                self.switch(Behaviour.POSITION)
            self.phase = Phase.AIR
            self.target = Setpoint(SetpointKind.POSITION, n, e, d, yaw=yaw)
        self.blocked_latched = False
        return MavResult.ACCEPTED

    def condition_yaw(self, angle_deg: float, direction: float, relative: float) -> MavResult:
        if not self.flying or not math.isfinite(angle_deg):
            return self.p.refused
        yaw = math.radians(angle_deg)
        if relative >= 0.5:
            yaw = self.kin.yaw + (yaw if direction >= 0 else -yaw)
        yaw = wrap_pi(yaw)
        if self.behaviour == Behaviour.POSITION and self.target is not None:
            self.target = self.target.with_yaw(yaw)
        else:
            self.hold_yaw = yaw
        return MavResult.ACCEPTED

    # ==== setpoints =======================================================================
    def refuse_setpoint(self, reason: str) -> None:
        """Count and report a setpoint that will not be flown (at most 1/s per reason)."""
        self.counters["setpoint_refused"] += 1
        self.params["FAKE_SP_REFUSED"] += 1
        self.out.text(Severity.WARNING, f"Setpoint refused: {reason}", key="sp_" + reason,
                      every_s=1.0)

    def accept_setpoint(self, sp: Setpoint) -> None:
        """A valid setpoint: the new target (held back while a GUIDED take-off climbs)."""
        self.stream.note(self.now_wall)
        if sp.differs(self.target if self.phase != Phase.TAKEOFF else self.pending):
            self.blocked_latched = False
        if not self.p.takeoff_is_a_mode and self.phase == Phase.TAKEOFF:
            self.pending = sp
            return
        self.target = sp
        if self.p.offboard and self.behaviour == Behaviour.POSITION:
            self.offboard_failsafe_since = None
            self._maybe_offboard_liftoff()

    def offboard_stream_ok(self) -> bool:
        """PX4: a setpoint within the last COM_OF_LOSS_T wall seconds (PX4's `OffboardChecks`;
        one setpoint is enough, as MAVSDK's offboard example sends). With `offboard_warmup_s`
        > 0, also a stream at > 2 Hz for that long (what PX4's docs advise, not its code)."""
        if not self.stream.recent(self.now_wall, self.params["COM_OF_LOSS_T"]):
            return False
        warmup = self.config.offboard_warmup_s
        return warmup <= 0 or self.stream.warm(self.now_wall, warmup)

    def _maybe_offboard_liftoff(self) -> None:
        t = self.target
        if self.armed and self.phase == Phase.GROUND and t is not None and (
                (t.kind == SetpointKind.POSITION and t.d < -0.1)
                or (t.kind == SetpointKind.VELOCITY and t.vd < 0)):
            self.phase = Phase.AIR
            self.took_off_since_arm = True
