"""Shortest paths on the plan's move table (8-connected, diagonals sqrt(2) x spacing).

`all_path_lengths` runs one Dijkstra per source (numba, a binary heap on arrays); `toward`
is the first move of a shortest path to a target. The move table is symmetric (a move allowed
from A to B is allowed from B to A), so a distance from a candidate is also a distance to it.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = ["all_path_lengths", "toward"]


@numba.njit(cache=True)
def _dijkstra(next_state: np.ndarray, step_m: np.ndarray, source: int, out: np.ndarray) -> None:
    n = next_state.shape[0]
    for i in range(n):
        out[i] = np.inf
    heap_d = np.empty(n * 8 + 1)
    heap_s = np.empty(n * 8 + 1, dtype=np.int64)
    size = 0
    out[source] = 0.0
    heap_d[0] = 0.0
    heap_s[0] = source
    size = 1
    while size > 0:
        d = heap_d[0]
        s = heap_s[0]
        size -= 1
        # pop: move the last element to the root and sift down
        heap_d[0] = heap_d[size]
        heap_s[0] = heap_s[size]
        i = 0
        while True:
            left = 2 * i + 1
            if left >= size:
                break
            c = left
            if left + 1 < size and heap_d[left + 1] < heap_d[left]:
                c = left + 1
            if heap_d[c] < heap_d[i]:
                heap_d[c], heap_d[i] = heap_d[i], heap_d[c]
                heap_s[c], heap_s[i] = heap_s[i], heap_s[c]
                i = c
            else:
                break
        if d > out[s]:
            continue
        for a in range(8):
            t = next_state[s, a]
            if t < 0:
                continue
            nd = d + step_m[a]
            if nd < out[t] - 1e-9:
                out[t] = nd
                j = size
                heap_d[j] = nd
                heap_s[j] = t
                size += 1
                while j > 0:
                    p = (j - 1) // 2
                    if heap_d[j] < heap_d[p]:
                        heap_d[j], heap_d[p] = heap_d[p], heap_d[j]
                        heap_s[j], heap_s[p] = heap_s[p], heap_s[j]
                        j = p
                    else:
                        break


@numba.njit(cache=True)
def _all(next_state: np.ndarray, step_m: np.ndarray, sources: np.ndarray,
         out: np.ndarray) -> None:
    row = np.empty(next_state.shape[0])
    for k in range(sources.shape[0]):
        _dijkstra(next_state, step_m, sources[k], row)
        for i in range(row.shape[0]):
            out[k, i] = row[i]


def all_path_lengths(next_state: NDArray[np.int64], step_m: NDArray[np.float64],
                     sources: NDArray[np.int64]) -> NDArray[np.float32]:
    """[len(sources), S] shortest path length (m) from each source to every cell (inf: none)."""
    out = np.empty((len(sources), next_state.shape[0]), dtype=np.float32)
    _all(np.ascontiguousarray(next_state, dtype=np.int64),
         np.ascontiguousarray(step_m, dtype=np.float64),
         np.ascontiguousarray(sources, dtype=np.int64), out)
    return out


@numba.njit(cache=True)
def toward(next_state: np.ndarray, step_m: np.ndarray, dist_row: np.ndarray, cell: int) -> int:
    """First action of a shortest path from `cell` to the source of `dist_row`; -1 if none or
    already there (ties go to the lowest action, so it is reproducible)."""
    best = np.inf
    best_a = -1
    if dist_row[cell] <= 0.0:
        return -1
    for a in range(8):
        t = next_state[cell, a]
        if t < 0:
            continue
        v = step_m[a] + dist_row[t]
        if v < best - 1e-6:
            best = v
            best_a = a
    return best_a
