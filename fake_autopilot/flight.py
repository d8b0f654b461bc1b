"""One physics step of the vehicle: the guidance its mode and phase give the controller, the
kinematics (with the wall rule), wall reports, phase transitions and automatic disarm.
"""

from __future__ import annotations

import math

from fake_autopilot import messages
from fake_autopilot.personality import Behaviour
from fake_autopilot.physics import Guidance, GuidanceKind
from fake_autopilot.protocol import Severity
from fake_autopilot.setpoints import Setpoint, SetpointKind
from fake_autopilot.vehicle import Phase, Vehicle

__all__ = ["fly", "guidance"]

RTL_HOME_RADIUS_M = 0.3     # RTL lands once this close to home
RTL_BLOCKED_S = 2.0         # sim seconds RTL may press against a wall before landing there
TAKEOFF_TOLERANCE_M = 0.1


def fly(v: Vehicle, dt: float) -> None:
    """Move by `dt` simulated seconds toward what the mode says; report walls."""
    k, faults = v.kin, v.config.faults
    n0, e0 = k.n, k.e
    res = k.step(dt, guidance(v))
    if faults.any:
        _faults(v, n0, e0)
    v.flown_h_m += math.hypot(k.n - n0, k.e - e0)
    v.odometry.moved(k.n - n0, k.e - e0)  # the estimate drifts with the truth flown
    v.odometry.elapsed(dt)
    if res.blocked and not v.blocked_latched:
        v.blocked_latched = True
        v.params["FAKE_WALL_HITS"] += 1
        x, y, _z, _h = v.plan_pose()
        v.out.text(Severity.WARNING, f"Wall: stopped at x={x:.2f} y={y:.2f}")
        v.out.send(messages.wall_hits(v))
    _transitions(v, res.blocked)


def _faults(v: Vehicle, n0: float, e0: float) -> None:
    """Fault injection after a physics step: a stalled climb, a vehicle stuck in place."""
    k, faults = v.kin, v.config.faults
    ceiling = faults.max_altitude_m
    if ceiling is not None and k.d < -ceiling:
        k.d, k.vd = -ceiling, 0.0
    if faults.stuck(v.flown_h_m):
        k.n, k.e, k.vn, k.ve = n0, e0, 0.0, 0.0


def guidance(v: Vehicle) -> Guidance:
    """What the position controller is to do this step."""
    k = v.kin
    if v.phase == Phase.GROUND:
        return Guidance(GuidanceKind.IDLE)
    speed = v.speed_override
    if v.phase == Phase.TAKEOFF:
        n, e, d = v.takeoff_point
        return Guidance(GuidanceKind.POSITION, n, e, d, speed_h_mps=speed)
    if v.phase == Phase.LANDING:
        n, e, _d = v.hold
        return Guidance(GuidanceKind.POSITION, n, e, 0.5, speed_h_mps=speed)
    b = v.behaviour
    if b == Behaviour.POSITION and v.target is not None:
        t = v.target
        face = v.p.faces_travel_without_yaw and t.yaw is None
        if t.kind == SetpointKind.VELOCITY:
            return Guidance(GuidanceKind.VELOCITY, vn=t.vn, ve=t.ve, vd=t.vd, yaw_rad=t.yaw,
                            face_travel=face, speed_h_mps=speed)
        # The companion's setpoint is in the estimate's frame: fly to where the estimate
        # would read it, with the yaw the estimate would call it.
        n, e = v.odometry.truth(t.n, t.e)
        yaw = None if t.yaw is None else t.yaw - v.odometry.yaw_error_rad
        return Guidance(GuidanceKind.POSITION, n, e, t.d, yaw_rad=yaw,
                        face_travel=face, speed_h_mps=speed)
    if b == Behaviour.RTL:
        hn, he, _hd = v.home
        return Guidance(GuidanceKind.POSITION, hn, he, k.d, face_travel=True,
                        speed_h_mps=speed)
    n, e, d = v.hold
    return Guidance(GuidanceKind.POSITION, n, e, d, yaw_rad=v.hold_yaw, speed_h_mps=speed,
                    face_travel=v.hold_yaw is None and v.p.hold_faces_travel
                    and math.hypot(n - k.n, e - k.e) > 1.0)


def _transitions(v: Vehicle, blocked: bool) -> None:
    k = v.kin
    if v.phase == Phase.TAKEOFF:
        if abs(k.d - v.takeoff_point[2]) < TAKEOFF_TOLERANCE_M:
            v.phase = Phase.AIR
            v.hold = v.takeoff_point
            if not v.p.takeoff_is_a_mode:
                n, e, d = v.takeoff_point
                v.target = v.pending or Setpoint(SetpointKind.POSITION, n, e, d)
                v.pending = None
            elif v.behaviour == Behaviour.TAKEOFF:
                v.switch(Behaviour.HOLD)
    elif v.phase == Phase.LANDING:
        if k.on_floor():
            v.phase = Phase.GROUND
            v.touchdown_at = v.sim_t
            v.out.text(Severity.INFO, "Landing detected")
    elif v.phase == Phase.AIR and v.behaviour == Behaviour.RTL:
        hn, he, _ = v.home
        if math.hypot(k.n - hn, k.e - he) < RTL_HOME_RADIUS_M:
            v.phase = Phase.LANDING
            v.hold = (k.n, k.e, k.d)
        elif blocked:
            if v.rtl_blocked_since is None:
                v.rtl_blocked_since = v.sim_t
                v.out.text(Severity.WARNING, "RTL blocked by a wall")
            elif v.sim_t - v.rtl_blocked_since > RTL_BLOCKED_S:
                v.out.text(Severity.WARNING, "RTL blocked: landing here")
                v.phase = Phase.LANDING
                v.hold = (k.n, k.e, k.d)
    _auto_disarm(v)


def _auto_disarm(v: Vehicle) -> None:
    if not (v.armed and v.phase == Phase.GROUND) or v.config.faults.no_auto_disarm:
        return
    rule = v.p.disarm
    if v.touchdown_at is not None:
        if v.sim_t - v.touchdown_at >= rule.after_land(v.params):
            v.disarm()
    elif not v.took_off_since_arm:
        delay = v.params[rule.preflight_param]
        if delay > 0 and v.sim_t - v.armed_at >= delay:
            v.disarm()
