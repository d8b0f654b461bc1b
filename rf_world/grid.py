"""The search grid: cells, the eight actions, allowed moves and shortest collision-free paths.

Cell centres are aligned with the take-off point `uav.start` (`sar_common.grid`: the start is a
cell centre and every setpoint a whole number of steps from the MAVLink local origin) and lie
strictly inside the plan. A cell is free when the drone's disk (radius `uav.radius_m`) fits
there. A move is allowed when the wall rule lets the whole straight segment be flown; a diagonal
move also needs both orthogonal neighbours free and reachable (no corner cutting). The action
table is `sar_common.actions`.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from rf_world.geometry import FloorPlanGeometry
from rf_world.mission import Mission
from sar_common import actions
from sar_common.grid import align_grid

__all__ = ["ACTIONS", "ACTION_NAMES", "HEADINGS_DEG", "GridSpec", "SearchGrid"]

# The action table of docs/DESIGN.md section 2 (`sar_common.actions`), as arrays for vectorised use.
ACTIONS: NDArray[np.int64] = np.array(actions.ACTION_DXDY, dtype=np.int64)
ACTION_NAMES: tuple[str, ...] = actions.ACTION_NAMES
HEADINGS_DEG: NDArray[np.float64] = np.array(actions.HEADINGS_DEG, dtype=np.float64)


@dataclass(frozen=True)
class GridSpec:
    """Cell (iy, ix) has its centre at (origin_x + ix*spacing, origin_y + iy*spacing)."""

    origin_x: float
    origin_y: float
    spacing_m: float
    nx: int
    ny: int

    @classmethod
    def for_mission(cls, mission: Mission) -> GridSpec:
        """The mission's grid, aligned with its take-off point (`sar_common.grid`)."""
        a = align_grid(mission.floorplan.size_m, mission.grid.spacing_m, mission.uav.start)
        return cls(origin_x=a.origin_x, origin_y=a.origin_y, spacing_m=a.spacing_m, nx=a.nx,
                   ny=a.ny)

    @property
    def shape(self) -> tuple[int, int]:
        return (self.ny, self.nx)

    @property
    def x_m(self) -> NDArray[np.float64]:
        return self.origin_x + np.arange(self.nx, dtype=np.float64) * self.spacing_m

    @property
    def y_m(self) -> NDArray[np.float64]:
        return self.origin_y + np.arange(self.ny, dtype=np.float64) * self.spacing_m

    def centers(self) -> NDArray[np.float64]:
        """Plan coordinates [ny, nx, 2] of every cell centre."""
        xx, yy = np.meshgrid(self.x_m, self.y_m)
        return np.stack([xx, yy], axis=-1)

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        """The (iy, ix) of the cell whose centre is nearest to plan point (x, y), clipped."""
        ix = int(np.clip(round((x - self.origin_x) / self.spacing_m), 0, self.nx - 1))
        iy = int(np.clip(round((y - self.origin_y) / self.spacing_m), 0, self.ny - 1))
        return iy, ix

    def center(self, iy: int, ix: int) -> tuple[float, float]:
        return (self.origin_x + ix * self.spacing_m, self.origin_y + iy * self.spacing_m)

    def state(self, iy: int, ix: int) -> int:
        return iy * self.nx + ix

    def to_meta(self) -> dict[str, float | int | list[int]]:
        return {"origin_x": self.origin_x, "origin_y": self.origin_y,
                "spacing_m": self.spacing_m, "nx": self.nx, "ny": self.ny,
                "shape": [self.ny, self.nx]}


class SearchGrid:
    """Free cells, the move table and shortest paths of one mission (pure, cached)."""

    def __init__(self, mission: Mission, geometry: FloorPlanGeometry | None = None) -> None:
        self.mission = mission
        self.geometry = geometry or FloorPlanGeometry(mission.floorplan)
        self.spec = GridSpec.for_mission(mission)
        self.radius_m = mission.uav.radius_m

    @cached_property
    def free(self) -> NDArray[np.bool_]:
        """[ny, nx] cells where the drone fits (clearance strictly above its radius)."""
        pts = self.spec.centers().reshape(-1, 2)
        clear = self.geometry.clearance_many(pts).reshape(self.spec.shape)
        return clear > self.radius_m + 1e-9

    @cached_property
    def allowed(self) -> NDArray[np.bool_]:
        """[ny, nx, 8]: may the drone fly action a from cell (iy, ix)?"""
        ny, nx = self.spec.shape
        free = self.free
        c = self.spec.centers()
        s = self.spec.spacing_m
        out = np.zeros((ny, nx, 8), dtype=bool)
        iy, ix = np.nonzero(free)
        for a, (dx, dy) in enumerate(ACTIONS):
            ty, tx = iy + dy, ix + dx
            inb = (ty >= 0) & (ty < ny) & (tx >= 0) & (tx < nx)
            sy, sx, ty, tx = iy[inb], ix[inb], ty[inb], tx[inb]
            ok = free[ty, tx]
            start = c[sy, sx]
            end = start + np.array([dx, dy], dtype=float) * s
            go = self.geometry.travel_many(start, end, self.radius_m)
            ok &= go >= np.linalg.norm(end - start, axis=1) - 1e-9
            out[sy, sx, a] = ok
        # No corner cutting: a diagonal also needs both orthogonal moves and their onward legs.
        for a in (1, 3, 5, 7):
            dx, dy = ACTIONS[a]
            a_x = 2 if dx > 0 else 6  # E or W
            a_y = 0 if dy > 0 else 4  # N or S
            sy, sx = np.nonzero(out[:, :, a])
            ok = out[sy, sx, a_x] & out[sy, sx, a_y]
            ok &= out[sy, sx + dx, a_y] & out[sy + dy, sx, a_x]
            out[sy, sx, a] = ok
        return out

    @cached_property
    def next_state(self) -> NDArray[np.int64]:
        """[n_states, 8] state reached by each action; -1 where the move is not allowed."""
        ny, nx = self.spec.shape
        idx = np.arange(ny * nx).reshape(ny, nx)
        out = np.full((ny * nx, 8), -1, dtype=np.int64)
        for a, (dx, dy) in enumerate(ACTIONS):
            tgt = np.roll(np.roll(idx, -dy, axis=0), -dx, axis=1)
            out[:, a] = np.where(self.allowed[:, :, a], tgt, -1).reshape(-1)
        return out

    def step_length_m(self, action: int) -> float:
        return actions.step_length_m(action, self.spec.spacing_m)

    def shortest_path_m(self, targets: NDArray[np.bool_]) -> NDArray[np.float64]:
        """[ny, nx] length (m) of the shortest allowed 8-connected path to any target cell.

        Dijkstra from the targets over the (symmetric) move graph; inf where unreachable.
        """
        ny, nx = self.spec.shape
        nxt = self.next_state
        dist = np.full(ny * nx, np.inf)
        heap: list[tuple[float, int]] = []
        for s0 in np.flatnonzero(targets.reshape(-1) & self.free.reshape(-1)):
            dist[s0] = 0.0
            heap.append((0.0, int(s0)))
        heapq.heapify(heap)
        step = [self.step_length_m(a) for a in range(8)]
        while heap:
            d, s = heapq.heappop(heap)
            if d > dist[s]:
                continue
            for a in range(8):
                t = int(nxt[s, a])
                if t < 0:
                    continue
                nd = d + step[a]
                if nd < dist[t] - 1e-12:
                    dist[t] = nd
                    heapq.heappush(heap, (nd, t))
        return dist.reshape(ny, nx)

    def shortest_path(self, start: tuple[int, int], targets: NDArray[np.bool_]
                      ) -> list[tuple[int, int]]:
        """One shortest cell path from `start` (iy, ix) to the target region; [] if none."""
        dist = self.shortest_path_m(targets).reshape(-1)
        s = self.spec.state(*start)
        if not np.isfinite(dist[s]):
            return []
        path = [s]
        while dist[s] > 0:
            nbrs = [(dist[t] + self.step_length_m(a), int(t))
                    for a, t in enumerate(self.next_state[s]) if t >= 0]
            _d, s = min(nbrs)
            path.append(s)
        return [divmod(p, self.spec.nx) for p in path]
