"""The shortest tour: from the start through every victim's found disc (issue 18's yardstick).

`shortest_tour_m(plan, start, discs)` is the length of the shortest path on the plan's move
graph that starts at `start` and enters every disc (a set of cells: the free cells within
`search.found_radius_m` of one victim), in the best order, ending in the last one. It is exact:
every order is tried (K! of them, K <= `EXACT_MAX`) and, for each, a dynamic programme over the
disc cells where the tour enters each disc (a path that enters a disc and leaves it again
counts its cells like any others). Distances are rf_world's Dijkstra on the plan
(`KnownPlan.path_m`), one run per disc cell. Beyond `EXACT_MAX` victims the order is the
nearest-neighbour one, an upper bound (said so in `TourResult.exact`).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from companion.search.plan import KnownPlan

__all__ = ["EXACT_MAX", "TourResult", "shortest_tour_m"]

EXACT_MAX = 6


@dataclass(frozen=True)
class TourResult:
    """The tour's length (m; inf when a disc cannot be reached), its order (indices of the
    discs) and whether it is exact."""

    length_m: float
    order: tuple[int, ...]
    exact: bool


def shortest_tour_m(plan: KnownPlan, start: int, discs: Sequence[NDArray[np.bool_]]
                    ) -> TourResult:
    """The shortest tour from `start` entering every disc (module docstring)."""
    k = len(discs)
    if k == 0:
        return TourResult(0.0, (), True)
    cells = [np.flatnonzero(d) for d in discs]
    if any(len(c) == 0 for c in cells):
        return TourResult(float("inf"), tuple(range(k)), True)
    # from[c] for every disc cell c: distance from c to every cell (the moves are symmetric)
    onehot = np.zeros(plan.n_cells, dtype=bool)
    field: dict[int, NDArray[np.float64]] = {}
    for c in {int(x) for cs in cells for x in cs} | {int(start)}:
        onehot[:] = False
        onehot[c] = True
        field[c] = plan.path_m(onehot)
    first = [field[int(start)][cs] for cs in cells]                      # [k][n_i]
    between = [[np.array([field[int(a)][cells[j]] for a in cells[i]]) for j in range(k)]
               for i in range(k)]                                         # [k][k][n_i, n_j]

    def length(order: Sequence[int]) -> float:
        cost = first[order[0]]
        for i, j in itertools.pairwise(order):
            cost = (cost[:, None] + between[i][j]).min(axis=0)
        return float(cost.min())

    if k <= EXACT_MAX:
        best = min(itertools.permutations(range(k)), key=length)
        return TourResult(length(best), tuple(best), True)
    order: list[int] = []
    left = set(range(k))
    here = int(start)
    while left:
        j = min(left, key=lambda j: (float(field[here][cells[j]].min()), j))
        order.append(j)
        left.remove(j)
        here = int(cells[j][int(np.argmin(field[here][cells[j]]))])
    return TourResult(length(order), tuple(order), False)
