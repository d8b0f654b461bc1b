"""The simulated world of offline training and evaluation, as flat arrays.

Built once per mission from rf_world's search grid (the one wall rule) and RSS map. States are
grid cells (state = iy*nx + ix). Semantics shared by training, evaluation and the baselines:

- flying action a into cell c, the drone reads `rss[a % n_headings, c]`: its heading is the
  direction it flew (a directional receiver's boresight);
- at an episode's start the drone has not flown yet; it yaws once around at take-off and reads
  the best heading (`start_rss` = max over headings), which is also the reading the `found`
  mask uses, so a start counts as found exactly when the map says its cell is found;
- the search ends when a reading is at or above the found threshold;
- a map's "no signal" (NaN, below the receiver's sensitivity) reads as the sensitivity level,
  so reward differences stay finite.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from rf_world.compiled import CompiledMission, compile_mission
from rf_world.found import require_found
from rf_world.grid import ACTIONS, SearchGrid
from rf_world.mission import Mission

__all__ = ["RssMapLike", "SimWorld"]


class RssMapLike(Protocol):
    """What training needs of an `rf_world.maps.RssMap`."""

    @property
    def rss_dbm(self) -> NDArray[np.float32]: ...  # [n_headings, ny, nx]

    @property
    def found(self) -> NDArray[np.bool_]: ...  # [ny, nx]

    @property
    def threshold_dbm(self) -> float: ...


@dataclass(frozen=True, eq=False)
class SimWorld:
    """Transition table, readings and reference distances of one mission."""

    mission: Mission
    grid: SearchGrid
    rss_map: Any
    next_state: NDArray[np.int64]  # [S, 8], -1 where blocked
    rss: NDArray[np.float64]  # [H, S]
    start_rss: NDArray[np.float64]  # [S]
    threshold_dbm: float
    step_len_m: NDArray[np.float64]  # [8]
    found: NDArray[np.bool_]  # [S]
    shortest_m: NDArray[np.float64]  # [S], to the nearest found cell; inf if unreachable
    mission_start: int

    @classmethod
    def build(cls, source: Mission | CompiledMission, rss_map: Any = None) -> SimWorld:
        """The world of a mission (compiled here from a parsed one); `rss_map` (an `RssMap` or
        any `RssMapLike`) defaults to `rf_world.maps.map_for` of it."""
        world = source if isinstance(source, CompiledMission) else compile_mission(source)
        mission = world.mission
        if rss_map is None:
            from rf_world.maps import map_for  # heavy: only when no map is given

            rss_map = map_for(world)
        grid = world.grid
        ny, nx = grid.spec.shape
        rss_dbm = np.asarray(rss_map.rss_dbm, dtype=np.float64)
        if rss_dbm.ndim != 3 or rss_dbm.shape[1:] != (ny, nx) or rss_dbm.shape[0] not in (1, 8):
            raise ValueError(f"RSS map shape {rss_dbm.shape} does not fit the grid "
                             f"[1 or 8, {ny}, {nx}] of mission {mission.name!r}")
        rss = rss_dbm.reshape(rss_dbm.shape[0], ny * nx)
        rss = np.where(np.isnan(rss), float(mission.uav.receiver.sensitivity_dbm), rss)
        free = grid.free.reshape(-1)
        found = np.asarray(rss_map.found, dtype=bool).reshape(-1) & free
        if not found.any():  # a search that cannot end: refused (NoFoundCellError)
            require_found(mission, rss_map)
        step = np.array([grid.step_length_m(a) for a in range(len(ACTIONS))], dtype=np.float64)
        shortest = grid.shortest_path_m(found.reshape(ny, nx)).reshape(-1)
        start = grid.spec.state(*grid.spec.cell_of(*mission.uav.start))
        return cls(mission=mission, grid=grid, rss_map=rss_map,
                   next_state=np.ascontiguousarray(grid.next_state, dtype=np.int64),
                   rss=np.ascontiguousarray(rss), start_rss=rss.max(axis=0),
                   threshold_dbm=float(rss_map.threshold_dbm), step_len_m=step, found=found,
                   shortest_m=shortest, mission_start=int(start))

    @property
    def n_states(self) -> int:
        return int(self.next_state.shape[0])

    @property
    def n_headings(self) -> int:
        return int(self.rss.shape[0])

    def state_of(self, x: float, y: float) -> int:
        """State of the cell nearest to plan point (x, y)."""
        return int(self.grid.spec.state(*self.grid.spec.cell_of(x, y)))

    @cached_property
    def shortest_reading_m(self) -> NDArray[np.float64]:
        """[S] shortest path (m) to a move whose reading at the flown heading is found.

        The flight's found test is the reading at the heading flown, so with a directional
        receiver a found cell may have to be entered from some directions only; this is the
        optimum under that rule (>= `shortest_m`, the reference of docs/DESIGN.md section 9,
        which ignores it).
        """
        n = self.n_states
        nxt = self.next_state
        dist = np.full(n, np.inf)
        src, act = np.nonzero(nxt >= 0)
        dst = nxt[src, act]
        hit = self.rss[act % self.n_headings, dst] >= self.threshold_dbm
        for s, a in zip(src[hit], act[hit], strict=True):
            dist[s] = min(dist[s], self.step_len_m[a])
        preds: list[list[tuple[int, float]]] = [[] for _ in range(n)]
        for s, a, t in zip(src, act, dst, strict=True):
            preds[t].append((int(s), float(self.step_len_m[a])))
        heap = [(float(d), int(s)) for s, d in enumerate(dist) if np.isfinite(d)]
        heapq.heapify(heap)
        while heap:
            d, t = heapq.heappop(heap)
            if d > dist[t]:
                continue
            for s, w in preds[t]:
                if d + w < dist[s] - 1e-12:
                    dist[s] = d + w
                    heapq.heappush(heap, (d + w, s))
        return dist

    def search_starts(self) -> NDArray[np.int64]:
        """Every free cell from which a found cell can be reached and that is not found itself."""
        ok = np.isfinite(self.shortest_m) & (self.shortest_m > 0) & ~self.found
        return np.flatnonzero(ok).astype(np.int64)
