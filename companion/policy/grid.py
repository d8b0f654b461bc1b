"""The search grid as a policy knows it, and what the drone observes at a decision.

Plan frame metres; the MAVLink local NED origin is the take-off point (docs/DESIGN.md section 2).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from companion.policy.errors import PolicyError
from sar_common.actions import ACTION_DXDY
from sar_common.grid import align_grid

__all__ = ["GridMeta", "Observation"]


@dataclass(frozen=True)
class GridMeta:
    """The search grid as the policy knows it (plan frame, metres).

    Cell (iy, ix) has its centre at (origin_x + ix*spacing_m, origin_y + iy*spacing_m); its
    state is iy*nx + ix. The MAVLink local NED origin is the take-off point (takeoff_x,
    takeoff_y): north = y - takeoff_y, east = x - takeoff_x.
    """

    origin_x: float
    origin_y: float
    spacing_m: float
    nx: int
    ny: int
    takeoff_x: float
    takeoff_y: float

    @property
    def n_states(self) -> int:
        return self.nx * self.ny

    @property
    def shape(self) -> tuple[int, int]:
        return (self.ny, self.nx)

    def state(self, iy: int, ix: int) -> int:
        return iy * self.nx + ix

    def cell(self, state: int) -> tuple[int, int]:
        """(iy, ix) of a state."""
        iy, ix = divmod(int(state), self.nx)
        return iy, ix

    def cell_of_plan(self, x: float, y: float) -> tuple[int, int]:
        """(iy, ix) of the cell whose centre is nearest to plan point (x, y), clipped."""
        ix = min(max(round((x - self.origin_x) / self.spacing_m), 0), self.nx - 1)
        iy = min(max(round((y - self.origin_y) / self.spacing_m), 0), self.ny - 1)
        return int(iy), int(ix)

    def plan_of_ned(self, north_m: float, east_m: float) -> tuple[float, float]:
        return (self.takeoff_x + east_m, self.takeoff_y + north_m)

    def cell_at_ned(self, north_m: float, east_m: float) -> int:
        """The navigation cell (iy*nx + ix) nearest to a local NED point, clipped to the grid."""
        return self.state(*self.cell_of_plan(*self.plan_of_ned(north_m, east_m)))

    def ned_of_plan(self, x: float, y: float) -> tuple[float, float]:
        """(north_m, east_m) of a plan point."""
        return (y - self.takeoff_y, x - self.takeoff_x)

    def center_plan(self, state: int) -> tuple[float, float]:
        iy, ix = self.cell(state)
        return (self.origin_x + ix * self.spacing_m, self.origin_y + iy * self.spacing_m)

    def center_ned(self, state: int) -> tuple[float, float]:
        """(north_m, east_m) of a state's cell centre."""
        return self.ned_of_plan(*self.center_plan(state))

    def neighbour(self, state: int, action: int) -> int | None:
        """The state one step along `action`, or None off the grid (walls are not known here)."""
        iy, ix = self.cell(state)
        dx, dy = ACTION_DXDY[action]
        ty, tx = iy + dy, ix + dx
        if 0 <= ty < self.ny and 0 <= tx < self.nx:
            return self.state(ty, tx)
        return None

    def target_ned(self, state: int, action: int) -> tuple[float, float]:
        """(north_m, east_m) setpoint of one step along `action` from `state`'s cell centre."""
        north, east = self.center_ned(state)
        dx, dy = ACTION_DXDY[action]
        return (north + dy * self.spacing_m, east + dx * self.spacing_m)

    @classmethod
    def aligned(cls, size_m: tuple[float, float], spacing_m: float,
                start: tuple[float, float]) -> GridMeta:
        """The grid of a plan of `size_m` with cells `spacing_m` apart, a centre at the take-off
        point `start` (the one alignment rule, `sar_common.grid`; plan frame metres)."""
        a = align_grid(size_m, spacing_m, start)
        return cls(origin_x=a.origin_x, origin_y=a.origin_y, spacing_m=a.spacing_m, nx=a.nx,
                   ny=a.ny, takeoff_x=float(start[0]), takeoff_y=float(start[1]))

    def to_meta(self) -> dict[str, Any]:
        return {"origin_x": self.origin_x, "origin_y": self.origin_y,
                "spacing_m": self.spacing_m, "nx": self.nx, "ny": self.ny,
                "shape": [self.ny, self.nx],
                "takeoff_x": self.takeoff_x, "takeoff_y": self.takeoff_y}

    @classmethod
    def from_meta(cls, data: Mapping[str, Any], source: str = "<policy>") -> GridMeta:
        def num(key: str) -> float:
            value = data.get(key)
            if isinstance(value, bool) or not isinstance(value, int | float) \
                    or not math.isfinite(value):
                raise PolicyError(source, f"meta.grid.{key}: expected a finite number, "
                                          f"got {value!r}")
            return float(value)

        def count(key: str) -> int:
            value = data.get(key)
            if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
                raise PolicyError(source, f"meta.grid.{key}: expected a positive integer, "
                                          f"got {value!r}")
            return value

        grid = cls(origin_x=num("origin_x"), origin_y=num("origin_y"),
                   spacing_m=num("spacing_m"), nx=count("nx"), ny=count("ny"),
                   takeoff_x=num("takeoff_x"), takeoff_y=num("takeoff_y"))
        if grid.spacing_m <= 0:
            raise PolicyError(source, f"meta.grid.spacing_m: must be > 0, got {grid.spacing_m}")
        return grid

    def differences(self, other: GridMeta) -> list[str]:
        """Human-readable differences, `self` being the policy's grid and `other` the expected."""
        out = []
        for key in ("origin_x", "origin_y", "spacing_m", "nx", "ny", "takeoff_x", "takeoff_y"):
            a, b = getattr(self, key), getattr(other, key)
            if not math.isclose(a, b, rel_tol=0.0, abs_tol=1e-9):
                out.append(f"grid.{key}: policy has {a:g}, expected {b:g}")
        return out


@dataclass(frozen=True)
class Observation:
    """What the companion knows at a decision: position in MAVLink local NED and the radio.

    `north_m`/`east_m` are relative to the take-off point; `rss_dbm` and `heading_deg` (degrees
    clockwise from north) are the last receiver reading, unused by the `cell` encoder.
    """

    north_m: float
    east_m: float
    rss_dbm: float | None = None
    heading_deg: float | None = None
