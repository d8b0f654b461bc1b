"""The plan a searcher is given: the grid, the free cells, the move table, path lengths.

A rescue team has the building's drawings, so every searcher may know the walls (docs/DESIGN.md
section 1); none knows the victim. The move table is rf_world's one wall rule (no corner
cutting); path lengths are the 8-connected shortest paths of docs/DESIGN.md section 9.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from companion.policy import GridMeta
from rf_world.compiled import CompiledMission, compile_mission
from rf_world.grid import SearchGrid
from rf_world.mission import Mission
from sar_common.actions import N_ACTIONS, step_length_m

__all__ = ["KnownPlan"]


@dataclass(frozen=True, eq=False)
class KnownPlan:
    """One mission's plan as navigation cells (state iy*nx + ix of `grid`), with the compiled
    mission (`world`) it was made from."""

    world: CompiledMission
    grid: GridMeta
    free: NDArray[np.bool_]            # [S]
    next_state: NDArray[np.int64]      # [S, 8], -1 where the move is not allowed
    xy: NDArray[np.float64]            # [S, 2] cell centres, plan metres
    search_grid: SearchGrid            # rf_world's: the wall rule and its shortest paths

    @classmethod
    def of(cls, source: Mission | CompiledMission) -> KnownPlan:
        """The plan of a compiled mission (a parsed one is compiled here)."""
        world = source if isinstance(source, CompiledMission) else compile_mission(source)
        sg, m = world.grid, world.mission
        grid = GridMeta.aligned(m.floorplan.size_m, m.grid.spacing_m,
                                (m.uav.start[0], m.uav.start[1]))
        if grid.shape != sg.spec.shape:
            raise ValueError(f"grid shapes disagree: {grid.shape} vs {sg.spec.shape}")
        xy = sg.spec.centers().reshape(-1, 2).astype(np.float64)
        return cls(world=world, grid=grid, free=sg.free.reshape(-1).copy(),
                   next_state=sg.next_state.copy(), xy=xy, search_grid=sg)

    @property
    def mission(self) -> Mission:
        return self.world.mission

    @property
    def n_cells(self) -> int:
        return self.grid.n_states

    @property
    def spacing_m(self) -> float:
        return self.grid.spacing_m

    @cached_property
    def step_m(self) -> NDArray[np.float64]:
        return np.array([step_length_m(a, self.spacing_m) for a in range(N_ACTIONS)])

    @cached_property
    def start_cell(self) -> int:
        return self.cell_of(*self.mission.uav.start)

    def cell_of(self, x: float, y: float) -> int:
        return self.grid.state(*self.grid.cell_of_plan(x, y))

    def allowed(self, cell: int) -> list[int]:
        return [a for a in range(N_ACTIONS) if self.next_state[cell, a] >= 0]

    def path_m(self, targets: NDArray[np.bool_]) -> NDArray[np.float64]:
        """[S] shortest allowed path length (m) from every cell to any target cell (inf: none):
        rf_world's Dijkstra (`SearchGrid.shortest_path_m`) on the plan's cells."""
        return self.search_grid.shortest_path_m(targets.reshape(self.grid.shape)).reshape(-1)

    def reachable_from(self, cell: int) -> NDArray[np.bool_]:
        """[S] the cells a path from `cell` reaches (`cell` included)."""
        return np.isfinite(self.path_m(np.arange(self.n_cells) == cell))

    def within_m(self, cell: int, radius_m: float) -> NDArray[np.bool_]:
        """[S] free cells whose centre is within `radius_m` (horizontal) of `cell`'s centre."""
        d = np.hypot(*(self.xy - self.xy[cell]).T)
        return (d <= radius_m + 1e-9) & self.free
