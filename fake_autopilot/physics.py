"""Multirotor kinematics on simulated time, with the floor plan's wall rule on every step.

Pure: no I/O, no clocks. The state is MAVLink local NED (metres, origin at the take-off point on
the floor); the plan frame is x = x0 + E, y = y0 + N, z = -D. Every step's horizontal motion
(the segment from the previous to the new position) goes through
`FloorPlanGeometry.stop_point`, so no controller output can carry the drone into a wall.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

from rf_world.geometry import FloorPlanGeometry

__all__ = ["Battery", "Guidance", "GuidanceKind", "Kinematics", "Limits", "wrap_pi"]

G = 9.80665
STOP_MARGIN_M = 1e-3  # FloorPlanGeometry.stop_point's default margin


def wrap_pi(a: float) -> float:
    """An angle (rad) wrapped to [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


@dataclass(frozen=True)
class Limits:
    """Controller limits (m/s, m/s^2, rad/s)."""

    speed_h_mps: float = 1.0
    speed_up_mps: float = 1.2
    speed_down_mps: float = 0.7
    accel_h_mps2: float = 2.0
    accel_v_mps2: float = 2.0
    yaw_rate_rps: float = math.radians(90)
    gain_pos: float = 1.8       # 1/s: speed command per metre of error near the target
    gain_yaw: float = 3.0       # 1/s


class GuidanceKind(StrEnum):
    IDLE = "idle"
    POSITION = "position"
    VELOCITY = "velocity"


@dataclass(frozen=True)
class Guidance:
    """What the position controller should do this step.

    `kind` POSITION: go to (n, e, d) m NED; VELOCITY: hold (vn, ve, vd) m/s; IDLE: stay on
    the ground, motors off or idling. `yaw_rad` a heading to turn to (None: keep it, unless
    `face_travel`, then face the target). `speed_h_mps`/`speed_down_mps` override the limits.
    """

    kind: GuidanceKind = GuidanceKind.IDLE
    n: float = 0.0
    e: float = 0.0
    d: float = 0.0
    vn: float = 0.0
    ve: float = 0.0
    vd: float = 0.0
    yaw_rad: float | None = None
    face_travel: bool = False
    speed_h_mps: float | None = None
    speed_up_mps: float | None = None
    speed_down_mps: float | None = None


@dataclass
class StepResult:
    blocked: bool = False
    """A wall stopped this step's horizontal motion."""


class Kinematics:
    """Point-mass multirotor with speed/acceleration limits and the wall rule."""

    def __init__(self, geometry: FloorPlanGeometry, start_xy: tuple[float, float],
                 radius_m: float, ceiling_m: float, limits: Limits) -> None:
        self.geometry = geometry
        self.x0, self.y0 = float(start_xy[0]), float(start_xy[1])
        self.radius_m = float(radius_m)
        self.ceiling_m = float(ceiling_m)
        self.limits = limits
        self.n = self.e = self.d = 0.0
        self.vn = self.ve = self.vd = 0.0
        self.yaw = 0.0
        self.yaw_rate = 0.0
        self.roll = self.pitch = 0.0
        self._free_centre: tuple[float, float] | None = None
        self._free_radius = 0.0
        self._blocked: tuple[tuple[float, float], float, float, float] | None = None
        self._clearance_at: tuple[tuple[float, float], float] | None = None

    # ---- frames ------------------------------------------------------------------------
    def plan_xy(self, n: float | None = None, e: float | None = None) -> tuple[float, float]:
        """Plan-frame (x, y) of a NED (n, e), default the vehicle's."""
        return (self.x0 + (self.e if e is None else e), self.y0 + (self.n if n is None else n))

    @property
    def altitude_m(self) -> float:
        return -self.d

    @property
    def heading_deg(self) -> float:
        """Heading, degrees clockwise from north in [0, 360)."""
        return math.degrees(self.yaw) % 360.0

    def on_floor(self) -> bool:
        return self.d >= -0.005

    # ---- the wall rule, with a cache ---------------------------------------------------
    def _free_move(self, a: tuple[float, float], b: tuple[float, float]
                   ) -> tuple[tuple[float, float], bool]:
        """Where the move a -> b (plan xy) ends, and whether a wall stopped it.

        The exact test is `FloorPlanGeometry.stop_point`, with two caches that give the same
        answers for less work:
        - inside a disk around a point of known clearance c, every disk of radius r whose
          centre stays within c - r - 1 mm of that point is wall free (with the stop margin to
          spare), so short steps there skip the exact test;
        - a blocked move remembers its start, direction and the distance to contact; a later
          move from the same point in the same direction (a vehicle pressed against a wall)
          has the same contact distance.
        """
        fc = self._free_centre
        if fc is not None:
            lim = self._free_radius
            if (math.hypot(a[0] - fc[0], a[1] - fc[1]) < lim
                    and math.hypot(b[0] - fc[0], b[1] - fc[1]) < lim):
                return b, False
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        if length == 0.0:
            return b, False
        ux, uy = (b[0] - a[0]) / length, (b[1] - a[1]) / length
        bc = self._blocked
        if bc is not None and bc[0] == a and abs(bc[1] - ux) < 1e-12 and abs(bc[2] - uy) < 1e-12:
            return self._finish_blocked(a, b, length, ux, uy, bc[3])
        if self._clearance_at is None or self._clearance_at[0] != a:
            self._clearance_at = (a, self.geometry.clearance(a))
        clearance = self._clearance_at[1]
        # keep the wall rule's 1 mm stop margin inside the cached disk too
        margin = clearance - self.radius_m - STOP_MARGIN_M
        if margin > 0.05:
            self._free_centre, self._free_radius = a, margin
            if length < margin:
                return b, False
        else:
            self._free_centre = None
        # Test the move stretched by the margin, so that short unblocked steps cannot close in
        # on a wall either: every position keeps the margin along its path.
        reach = length + STOP_MARGIN_M
        b_ext = (a[0] + ux * reach, a[1] + uy * reach)
        end, blocked = self.geometry.stop_point(a, b_ext, self.radius_m, STOP_MARGIN_M)
        if not blocked:
            return b, False
        go = math.hypot(end[0] - a[0], end[1] - a[1])
        contact = go + STOP_MARGIN_M if go > 0 else 0.0   # 0.0: within the margin already
        self._blocked = (a, ux, uy, contact)
        return self._finish_blocked(a, b, length, ux, uy, contact)

    @staticmethod
    def _finish_blocked(a: tuple[float, float], b: tuple[float, float], length: float,
                        ux: float, uy: float, contact: float
                        ) -> tuple[tuple[float, float], bool]:
        """The end of a move of `length` along (ux, uy) whose contact distance is known."""
        if contact > 0 and length + STOP_MARGIN_M <= contact:
            return b, False
        go = max(0.0, contact - STOP_MARGIN_M)
        if go < 2 * STOP_MARGIN_M:
            # Already stopped at this wall: stay put rather than creep closer step by step
            # (the margin is measured along the path, so oblique re-tries would close in).
            return a, True
        return (a[0] + ux * go, a[1] + uy * go), True

    # ---- one step ----------------------------------------------------------------------
    def step(self, dt: float, g: Guidance) -> StepResult:
        """Advance `dt` simulated seconds under guidance `g`."""
        lim = self.limits
        result = StepResult()
        if g.kind == GuidanceKind.IDLE:
            self.vn = self.ve = self.vd = 0.0
            self.yaw_rate = 0.0
            self.roll = self.pitch = 0.0
            return result
        vmax_h = g.speed_h_mps if g.speed_h_mps is not None else lim.speed_h_mps
        vmax_up = g.speed_up_mps if g.speed_up_mps is not None else lim.speed_up_mps
        vmax_dn = g.speed_down_mps if g.speed_down_mps is not None else lim.speed_down_mps
        if g.kind == GuidanceKind.POSITION:
            en, ee, ed = g.n - self.n, g.e - self.e, g.d - self.d
            dist_h = math.hypot(en, ee)
            if dist_h > 1e-9:
                sp = min(vmax_h, math.sqrt(2 * lim.accel_h_mps2 * 0.8 * dist_h),
                         lim.gain_pos * dist_h)
                wn, we = en / dist_h * sp, ee / dist_h * sp
            else:
                wn = we = 0.0
            dist_v = abs(ed)
            sv = min(vmax_dn if ed > 0 else vmax_up,
                     math.sqrt(2 * lim.accel_v_mps2 * 0.8 * dist_v), lim.gain_pos * dist_v)
            wd = math.copysign(sv, ed) if dist_v > 1e-9 else 0.0
        else:
            wn, we, wd = g.vn, g.ve, g.vd
            sp = math.hypot(wn, we)
            if sp > vmax_h:
                wn, we = wn / sp * vmax_h, we / sp * vmax_h
            wd = max(-vmax_up, min(vmax_dn, wd))
            en, ee, dist_h = wn, we, math.hypot(wn, we)
        # acceleration limits
        dn, de = wn - self.vn, we - self.ve
        dvh = math.hypot(dn, de)
        amax = lim.accel_h_mps2 * dt
        if dvh > amax:
            dn, de = dn / dvh * amax, de / dvh * amax
        dvd = max(-lim.accel_v_mps2 * dt, min(lim.accel_v_mps2 * dt, wd - self.vd))
        self.vn += dn
        self.ve += de
        self.vd += dvd
        # attitude from the horizontal acceleration (smoothed)
        an, ae = dn / dt, de / dt
        cy, sy = math.cos(self.yaw), math.sin(self.yaw)
        fwd, right = an * cy + ae * sy, -an * sy + ae * cy
        k = min(1.0, dt * 10)
        self.pitch += (-math.atan2(fwd, G) - self.pitch) * k
        self.roll += (math.atan2(right, G) - self.roll) * k
        # horizontal motion through the wall rule
        a = self.plan_xy()
        b = (a[0] + self.ve * dt, a[1] + self.vn * dt)
        end, blocked = self._free_move(a, b)
        if blocked:
            self.vn = self.ve = 0.0
            result.blocked = True
        self.e, self.n = end[0] - self.x0, end[1] - self.y0
        # vertical motion between floor and ceiling (clearance kept from the ceiling)
        d_new = self.d + self.vd * dt
        top = -(self.ceiling_m - self.radius_m)
        if d_new > 0.0:
            d_new, self.vd = 0.0, 0.0
        elif d_new < top:
            d_new, self.vd = top, 0.0
        self.d = d_new
        # yaw
        target = g.yaw_rad
        if target is None and g.face_travel and dist_h > 0.5:
            target = math.atan2(ee, en)
        if target is not None and math.isfinite(target):
            err = wrap_pi(target - self.yaw)
            rate = max(-lim.yaw_rate_rps, min(lim.yaw_rate_rps, lim.gain_yaw * err))
            if abs(rate * dt) > abs(err):
                rate = err / dt
        else:
            rate = 0.0
        self.yaw_rate = rate
        self.yaw = wrap_pi(self.yaw + rate * dt)
        return result


class Battery:
    """A linear battery: `endurance_s` sim seconds from full to empty while armed."""

    FULL_V = 16.8
    EMPTY_V = 14.0

    def __init__(self, endurance_s: float, start_pct: float = 100.0) -> None:
        self.endurance_s = float(endurance_s)
        self.fraction = max(0.0, min(1.0, start_pct / 100.0))
        self.current_a = 0.0
        self.consumed_mah = 0.0

    def step(self, dt: float, armed: bool, flying: bool) -> None:
        """Drain `dt` simulated seconds."""
        if armed:
            self.fraction = max(0.0, self.fraction - dt / self.endurance_s)
        self.current_a = 15.0 if flying else (3.0 if armed else 0.5)
        self.consumed_mah += self.current_a * dt / 3.6

    @property
    def voltage_v(self) -> float:
        return self.EMPTY_V + (self.FULL_V - self.EMPTY_V) * self.fraction

    @property
    def percent(self) -> int:
        return int(round(self.fraction * 100))
