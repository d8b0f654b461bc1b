"""The way home on the grid: shortest paths to the take-off cell over moves known to be free.

The moves are a table `[S, 8]` of the cell each action leads to (-1: not allowed). A searcher's
flight has the building's plan (`companion.search.plan.KnownPlan.next_state`, rf_world's wall
rule); a cell policy's flight has no plan and learns the moves it flew (`add_flown`): a move
that arrived is free both ways, so the way home is then at worst the way it came. Path lengths
count a diagonal as spacing x sqrt(2), as everywhere (docs/DESIGN.md section 9). Pure.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from numpy.typing import NDArray

from sar_common.actions import N_ACTIONS, step_length_m

__all__ = ["HomeRoute"]

_OPPOSITE = [(a + N_ACTIONS // 2) % N_ACTIONS for a in range(N_ACTIONS)]
"""The action that undoes each action (N <-> S, NE <-> SW, ...)."""


class HomeRoute:
    """Distances to `home` and the legs that fly them, over `moves` (copied)."""

    def __init__(self, moves: NDArray[np.int64], home: int, spacing_m: float) -> None:
        self.moves = np.array(moves, dtype=np.int64, copy=True)
        if self.moves.ndim != 2 or self.moves.shape[1] != N_ACTIONS:
            raise ValueError(f"moves: expected [S, {N_ACTIONS}], got {self.moves.shape}")
        if not 0 <= home < len(self.moves):
            raise ValueError(f"home cell {home} outside the {len(self.moves)} cells")
        self.home = home
        self.step_m = [step_length_m(a, spacing_m) for a in range(N_ACTIONS)]
        self._dist: list[float] | None = None

    @classmethod
    def learnt(cls, n_cells: int, home: int, spacing_m: float) -> HomeRoute:
        """No move known yet: `add_flown` teaches them."""
        return cls(np.full((n_cells, N_ACTIONS), -1, dtype=np.int64), home, spacing_m)

    def add_flown(self, a: int, b: int, action: int) -> None:
        """A move from `a` along `action` arrived at `b`: free, and so is its way back."""
        if self.moves[a, action] != b or self.moves[b, _OPPOSITE[action]] != a:
            self.moves[a, action] = b
            self.moves[b, _OPPOSITE[action]] = a
            self._dist = None

    def _distances(self) -> list[float]:
        """Metres from every cell to home (inf: no known way): Dijkstra on the reversed moves."""
        if self._dist is not None:
            return self._dist
        n = len(self.moves)
        into: list[list[tuple[int, float]]] = [[] for _ in range(n)]
        for cell, action in zip(*np.nonzero(self.moves >= 0), strict=True):
            into[int(self.moves[cell, action])].append((int(cell), self.step_m[action]))
        dist = [math.inf] * n
        dist[self.home] = 0.0
        heap = [(0.0, self.home)]
        while heap:
            d, cell = heapq.heappop(heap)
            if d > dist[cell]:
                continue
            for before, length in into[cell]:
                if d + length < dist[before]:
                    dist[before] = d + length
                    heapq.heappush(heap, (d + length, before))
        self._dist = dist
        return dist

    def distance_m(self, cell: int) -> float:
        """The shortest known path from `cell` home (m); inf when none is known."""
        return self._distances()[cell]

    def legs(self, cell: int) -> list[int]:
        """The cells to fly to from `cell`, in order, home last: the shortest path with each
        straight run of one action merged into one leg. [] at home; ValueError without a
        known way."""
        dist = self._distances()
        if not math.isfinite(dist[cell]):
            raise ValueError(f"no known way home from cell {cell}")
        legs: list[int] = []
        last_action: int | None = None
        while cell != self.home:
            best = min((self.step_m[a] + dist[int(self.moves[cell, a])], a)
                       for a in range(N_ACTIONS) if self.moves[cell, a] >= 0)
            action = best[1]
            cell = int(self.moves[cell, action])
            if action == last_action:
                legs[-1] = cell
            else:
                legs.append(cell)
            last_action = action
        return legs
