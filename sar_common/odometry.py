"""A drifting position estimate: the odometry of a drone without GPS (optical flow, VIO).

Indoors a drone's local position comes from odometry, and it drifts: around 1 % of the distance
flown, plus a slow yaw drift. Here the estimate is the truth plus an offset that grows with the
distance flown: each metre adds `pct` % of a metre along a direction that wanders as a seeded
random walk (it decorrelates over `corr_m` metres flown, so the error grows about linearly over
a corridor and more slowly over a long search); the yaw estimate drifts at `yaw_deg_per_min`,
and the odometry turns every displacement by that error. One rule for the autopilot's estimator
(`fake-autopilot --odometry-drift`) and the evaluation's drifting flights.

Frames: any right-handed horizontal pair with yaw measured from the first axis toward the second
(MAVLink's north, east); the evaluation uses it with the plan's (y, x).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["OdometryDrift"]


class OdometryDrift:
    """The estimate's error: `offset` (m, estimate minus truth) and `yaw_error_rad`."""

    def __init__(self, *, pct: float, rng: np.random.Generator, yaw_deg_per_min: float = 0.0,
                 corr_m: float = 20.0) -> None:
        if not (math.isfinite(pct) and 0.0 <= pct <= 100.0):
            raise ValueError(f"odometry drift: {pct!r} % must be in 0..100")
        if not math.isfinite(yaw_deg_per_min):
            raise ValueError(f"yaw drift: {yaw_deg_per_min!r} deg/min must be finite")
        if not (math.isfinite(corr_m) and corr_m > 0):
            raise ValueError(f"drift correlation length: {corr_m!r} m must be > 0")
        self.pct = pct
        self.yaw_deg_per_min = yaw_deg_per_min
        self.corr_m = corr_m
        self._rng = rng
        self._direction = float(rng.uniform(0.0, 2.0 * math.pi))
        self.offset = (0.0, 0.0)
        self.yaw_error_rad = 0.0
        self.flown_m = 0.0

    @property
    def active(self) -> bool:
        return self.pct > 0.0 or self.yaw_deg_per_min != 0.0

    def moved(self, d1: float, d2: float) -> None:
        """The vehicle truly moved by (d1, d2) metres: the offset grows by the odometry's error."""
        dist = math.hypot(d1, d2)
        if dist == 0.0 or not self.active:
            return
        self.flown_m += dist
        o1, o2 = self.offset
        if self.pct > 0.0:
            self._direction += float(self._rng.standard_normal()) * math.sqrt(dist / self.corr_m)
            k = self.pct / 100.0 * dist
            o1 += k * math.cos(self._direction)
            o2 += k * math.sin(self._direction)
        if self.yaw_error_rad != 0.0:  # the odometry turns the displacement by its yaw error
            c, s = math.cos(self.yaw_error_rad), math.sin(self.yaw_error_rad)
            o1 += c * d1 - s * d2 - d1
            o2 += s * d1 + c * d2 - d2
        self.offset = (o1, o2)

    def elapsed(self, dt_s: float) -> None:
        """`dt_s` seconds passed: the yaw estimate drifts."""
        self.yaw_error_rad += math.radians(self.yaw_deg_per_min * dt_s / 60.0)

    def estimate(self, p1: float, p2: float) -> tuple[float, float]:
        """The estimated position of the true position (p1, p2)."""
        return p1 + self.offset[0], p2 + self.offset[1]

    def truth(self, e1: float, e2: float) -> tuple[float, float]:
        """The true position whose estimate is (e1, e2)."""
        return e1 - self.offset[0], e2 - self.offset[1]
