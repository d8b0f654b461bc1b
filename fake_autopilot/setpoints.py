"""Setpoints and frames: SET_POSITION_TARGET_LOCAL_NED read into a local NED target, and the
stream of them that PX4's OFFBOARD depends on.

Pure: the vehicle's pose and the wall time are handed in. A setpoint that cannot be flown is
refused with a reason (`SetpointRefused`); the vehicle reports and counts it and keeps its target.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

from fake_autopilot.protocol import PositionTarget
from sar_common.mav.ids import TypeMask

__all__ = ["Bounds", "FrameRule", "Setpoint", "SetpointKind", "SetpointRefused",
           "SetpointStream", "read_target"]

ABSURD_M = 1e4          # |position| at or beyond this is refused as absurd
MAX_SPEED_MPS = 20.0    # |velocity| beyond this is refused as absurd
STREAM_GAP_S = 0.5      # wall seconds without a setpoint that end a stream (PX4: > 2 Hz)


class SetpointKind(StrEnum):
    POSITION = "position"
    VELOCITY = "velocity"


@dataclass(frozen=True)
class Setpoint:
    """A position (m NED) or velocity (m/s NED) target, with an optional yaw (rad)."""

    kind: SetpointKind
    n: float = 0.0
    e: float = 0.0
    d: float = 0.0
    vn: float = 0.0
    ve: float = 0.0
    vd: float = 0.0
    yaw: float | None = None

    def differs(self, other: Setpoint | None) -> bool:
        """Far enough from `other` (1 cm, summed over the axes) to be a new target."""
        if other is None or other.kind != self.kind:
            return True
        return (abs(self.n - other.n) + abs(self.e - other.e) + abs(self.d - other.d)
                + abs(self.vn - other.vn) + abs(self.ve - other.ve)
                + abs(self.vd - other.vd)) > 0.01

    def with_yaw(self, yaw: float | None) -> Setpoint:
        return Setpoint(self.kind, self.n, self.e, self.d, self.vn, self.ve, self.vd, yaw)


@dataclass(frozen=True)
class FrameRule:
    """How a personality reads one MAV_FRAME of SET_POSITION_TARGET_LOCAL_NED."""

    offset: bool = False          # the position is relative to the vehicle's
    body_position: bool = False   # ... and rotated by its yaw (forward, right, down)
    body_velocity: bool = False   # the velocity is rotated by the vehicle's yaw


class SetpointRefused(Exception):
    """A setpoint the vehicle will not fly; `reason` goes into its STATUSTEXT."""

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(reason)


@dataclass(frozen=True)
class Bounds:
    """Where a position setpoint may lie: inside the building's outline, floor to ceiling.

    `x0`, `y0`: the plan-frame take-off point (the NED origin); sizes in metres.
    """

    x0: float
    y0: float
    width_m: float
    depth_m: float
    ceiling_m: float

    def check(self, n: float, e: float, d: float) -> None:
        """Raise `SetpointRefused` unless NED (n, e, d) is a position the vehicle may hold."""
        if not all(math.isfinite(v) and abs(v) < ABSURD_M for v in (n, e, d)):
            raise SetpointRefused("NaN or absurd")
        x, y = self.x0 + e, self.y0 + n
        if not (0.0 <= x <= self.width_m and 0.0 <= y <= self.depth_m):
            raise SetpointRefused("outside the building")
        if not -0.5 <= -d <= self.ceiling_m:
            raise SetpointRefused("altitude outside floor..ceiling")


def _rotate(x: float, y: float, yaw: float) -> tuple[float, float]:
    """Body (forward, right) to (north, east) at heading `yaw` (rad)."""
    cy, sy = math.cos(yaw), math.sin(yaw)
    return x * cy - y * sy, x * sy + y * cy


def read_target(m: PositionTarget, rule: FrameRule | None, pose: tuple[float, float, float, float],
                bounds: Bounds) -> Setpoint:
    """The local NED setpoint `m` asks for, the vehicle being at `pose` (n, e, d m, yaw rad).

    `rule` is the personality's reading of `m.frame` (None: a frame it does not accept).
    Position and velocity targets are supported (all three axes), with or without yaw.
    """
    if rule is None:
        raise SetpointRefused(f"frame {m.frame} unsupported")
    mask = m.type_mask
    yaw = None if mask & TypeMask.YAW else m.yaw
    if yaw is not None and not math.isfinite(yaw):
        raise SetpointRefused("NaN or absurd")
    n0, e0, d0, yaw0 = pose
    if mask & TypeMask.POSITION == 0:
        x, y, z = m.x, m.y, m.z
        if not all(math.isfinite(v) and abs(v) < ABSURD_M for v in (x, y, z)):
            raise SetpointRefused("NaN or absurd")
        if rule.body_position:
            x, y = _rotate(x, y, yaw0)
        if rule.offset:
            x, y, z = n0 + x, e0 + y, d0 + z
        bounds.check(x, y, z)
        return Setpoint(SetpointKind.POSITION, x, y, z, yaw=yaw)
    if mask & TypeMask.POSITION == TypeMask.POSITION and mask & TypeMask.VELOCITY == 0:
        vn, ve, vd = m.vx, m.vy, m.vz
        if not all(math.isfinite(v) and abs(v) <= MAX_SPEED_MPS for v in (vn, ve, vd)):
            raise SetpointRefused("NaN or absurd")
        if rule.body_velocity:
            vn, ve = _rotate(vn, ve, yaw0)
        return Setpoint(SetpointKind.VELOCITY, vn=vn, ve=ve, vd=vd, yaw=yaw)
    raise SetpointRefused(f"type_mask {mask} unsupported")


class SetpointStream:
    """When setpoints arrived (wall s): PX4 takes OFFBOARD only while they are recent (and,
    with the `--offboard-warmup` option, only from a stream that has lasted)."""

    def __init__(self) -> None:
        self.start_wall: float | None = None
        self.last_wall: float | None = None

    def note(self, now_wall: float) -> None:
        """A setpoint arrived; a gap longer than `STREAM_GAP_S` starts a new stream."""
        if self.last_wall is None or now_wall - self.last_wall > STREAM_GAP_S:
            self.start_wall = now_wall
        self.last_wall = now_wall

    def warm(self, now_wall: float, warmup_s: float) -> bool:
        """A live stream (> 2 Hz) that has lasted `warmup_s`."""
        if self.last_wall is None or self.start_wall is None:
            return False
        if now_wall - self.last_wall > STREAM_GAP_S:
            return False
        return now_wall - self.start_wall >= warmup_s - 1e-6

    def recent(self, now_wall: float, within_s: float) -> bool:
        """A setpoint arrived less than `within_s` ago: PX4's "offboard available"
        (`OffboardChecks`: the last offboard_control_mode is younger than COM_OF_LOSS_T)."""
        return self.last_wall is not None and now_wall - self.last_wall < within_s

    def silent_for(self, now_wall: float) -> float | None:
        """Wall seconds since the last setpoint (None: there never was one)."""
        return None if self.last_wall is None else now_wall - self.last_wall
