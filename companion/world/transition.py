"""The step rules of the search on the grid, once, for numba and for plain Python alike.

Every function here is `numba.njit(cache=True)`: the training kernel inlines them in nopython
mode and plain Python (the reference loop, the evaluation, the flight's decision, the Gymnasium
environment) calls the same compiled code. Cells are navigation cells, `iy*nx + ix`; actions
are the eight of docs/DESIGN.md section 2 (0 = N ... 7 = NW, `sar_common.actions`).

- A move follows the move table (`rf_world.grid.SearchGrid.next_state`, the one wall rule):
  `move(next_state, cell, a)` is the cell reached, -1 when the move is blocked.
- A set of actions is an 8-bit mask (bit a set: action a is in it), so a rule reads as set
  algebra and costs no allocation: `allowed_actions` (the move table's), `on_grid_actions` (the
  grid's edges only, for a drone that learns of walls by flying into them).
- A blocked move is replaced by a random action (the paper's Algorithm 1): the k-th, in action
  order, of the set `options & ~refused`, with k drawn uniformly below its size by the caller's
  generator (`replacement`, `nth_action`). Training refuses only the blocked action and knows
  the table; the flight and the evaluation refuse every action a wall stopped at this cell and
  know only the grid. The draw stays with the caller, so each keeps its random stream:
  SplitMix64 in training (`companion.training.rng`), a numpy Generator in flight.
- The reading after flying action a into cell c is `rss[a % n_headings, c]` (a directional
  receiver looks where it flew; an omni map has one heading); a move is `found` when that
  reading is at or above the threshold.
- A step of action a covers spacing x sqrt(2) for a diagonal (`step_length_m`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["ALL_ACTIONS", "action_count", "allowed_actions", "is_found", "move", "nth_action",
           "on_grid_actions", "reading", "replacement", "step_length_m"]

N_ACTIONS = 8
ALL_ACTIONS = (1 << N_ACTIONS) - 1
"""The set of all eight actions."""

# (dx, dy) of each action, as sar_common.actions.ACTION_DXDY (checked by a test).
_DX = (0, 1, 1, 1, 0, -1, -1, -1)
_DY = (1, 1, 0, -1, -1, -1, 0, 1)


@numba.njit(cache=True)
def move(next_state: np.ndarray, cell: int, action: int) -> int:
    """The cell one step along `action` from `cell` on the move table; -1 when blocked."""
    return int(next_state[cell, action])


@numba.njit(cache=True)
def allowed_actions(next_state: np.ndarray, cell: int) -> int:
    """The set of actions the move table allows at `cell`."""
    out = 0
    for a in range(N_ACTIONS):
        if next_state[cell, a] >= 0:
            out |= 1 << a
    return out


@numba.njit(cache=True)
def on_grid_actions(nx: int, ny: int, cell: int) -> int:
    """The set of actions that stay on an nx x ny grid from `cell` (walls unknown)."""
    iy = cell // nx
    ix = cell - iy * nx
    out = 0
    for a in range(N_ACTIONS):
        tx = ix + _DX[a]
        ty = iy + _DY[a]
        if 0 <= tx < nx and 0 <= ty < ny:
            out |= 1 << a
    return out


@numba.njit(cache=True)
def action_count(actions: int) -> int:
    """How many actions the set holds."""
    n = 0
    for a in range(N_ACTIONS):
        if (actions >> a) & 1:
            n += 1
    return n


@numba.njit(cache=True)
def nth_action(actions: int, k: int) -> int:
    """The k-th action of the set in action order (k from 0); -1 when it has fewer."""
    for a in range(N_ACTIONS):
        if (actions >> a) & 1:
            if k == 0:
                return a
            k -= 1
    return -1


@numba.njit(cache=True)
def replacement(options: int, refused: int, k: int) -> int:
    """The random replacement of a refused move: the k-th of `options` not in `refused`.

    Draw k below `action_count(options & ~refused)` (the caller's generator); -1 if none.
    """
    left = options & ~refused
    for a in range(N_ACTIONS):
        if (left >> a) & 1:
            if k == 0:
                return a
            k -= 1
    return -1


@numba.njit(cache=True)
def reading(rss: np.ndarray, action: int, cell: int) -> float:
    """The reading (dBm) after flying `action` into `cell`: rss[action % n_headings, cell]."""
    return float(rss[action % rss.shape[0], cell])


@numba.njit(cache=True)
def is_found(rss: np.ndarray, action: int, cell: int, threshold_dbm: float) -> bool:
    """Does the reading after flying `action` into `cell` reach the found threshold?"""
    return bool(rss[action % rss.shape[0], cell] >= threshold_dbm)


@numba.njit(cache=True)
def step_length_m(action: int, spacing_m: float) -> float:
    """Metres flown by one step of `action`: spacing, x sqrt(2) for a diagonal."""
    return spacing_m * (math.sqrt(2.0) if action % 2 else 1.0)
