"""The `belief` state encoder and the per-reading step shared by training and flight (numba).

A state is built only from what the drone has observed (its readings folded into the belief,
the wall it met, its place on the plan), never from the victim's position:

    direction  9  `belief`: the first move of a shortest path to the belief's target (the
                  candidate whose found-radius disc holds the most mass), or "here" within
                  `here_m` of it; `descent`: the move that most lowers the expected path
                  distance to the victim under the posterior tempered by `beta`
                  (`descent_move`), or "here" where staying is best
    confidence 3  that disc's mass: < 0.25, < 0.6, >= 0.6
    trend      2  the last reading rose above the one before (no signal counts as the floor)
    wall       2  the last move was stopped by a wall

9 x 3 x 2 x 2 = 108 states (both `belief` and `descent`). The `reactive` encoder, the candidate
without a belief, uses the reading level (6 bands), the trend (2), the heading (8) and the wall
flag (2): 192 states.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from companion.search.belief import belief_update, mass_near, normalise, target_mass
from companion.search.paths import toward

__all__ = ["ENCODERS", "N_STATES", "declares", "descent_costs", "descent_move", "encode_belief",
           "encode_reactive", "locate_step", "observe_step", "push_reading"]

N_STATES = {"belief": 108, "reactive": 192, "descent": 108}
ENCODERS = tuple(N_STATES)
_CONF = (0.25, 0.6)


@numba.njit(cache=True)
def declares(here: float, z_best: float, threshold_dbm: float, params: np.ndarray) -> bool:
    """The stop rule (see `BeliefParams`): enough mass here and a strong enough reading among
    the last few (`z_best`, from `push_reading`)."""
    return here >= params[3] and not math.isnan(z_best) and z_best >= threshold_dbm - params[5]


@numba.njit(cache=True)
def push_reading(recent: np.ndarray, z: float) -> float:
    """Shift reading `z` (NaN: no signal) into `recent` (the last len(recent) readings, newest
    first; NaN-filled at a search's start) and return the strongest of them (NaN if none)."""
    for i in range(recent.shape[0] - 1, 0, -1):
        recent[i] = recent[i - 1]
    recent[0] = z
    best = math.nan
    for i in range(recent.shape[0]):
        if not math.isnan(recent[i]) and (math.isnan(best) or recent[i] > best):
            best = recent[i]
    return best


@numba.njit(cache=True)
def encode_belief(direction: int, conf: float, rising: bool, wall: bool) -> int:
    c = 0 if conf < _CONF[0] else (1 if conf < _CONF[1] else 2)
    return ((direction * 3 + c) * 2 + int(rising)) * 2 + int(wall)


@numba.njit(cache=True)
def encode_reactive(z: float, threshold_dbm: float, rising: bool, heading: int,
                    wall: bool) -> int:
    if math.isnan(z):
        band = 0
    else:
        gap = threshold_dbm - z
        band = 5 if gap <= 0 else (4 if gap < 5 else (3 if gap < 15 else (2 if gap < 30
                                                                           else 1)))
    return ((band * 2 + int(rising)) * 8 + heading) * 2 + int(wall)


@numba.njit(cache=True)
def descent_costs(logw: np.ndarray, beta: float, dist_m: np.ndarray, next_state: np.ndarray,
                  cell: int, acc: np.ndarray) -> None:
    """acc[a] = the expected path distance (m) to the victim from the cell move a leads to,
    under the posterior tempered by `beta` (weights exp(beta log w); beta > 1 leans toward the
    likeliest hypotheses); acc[8] from `cell` itself; inf for a move the plan refuses.
    Hypotheses whose tempered weight is below e^-30 of the best are skipped (`belief_update`
    keeps the best at 0)."""
    for a in range(9):
        acc[a] = 0.0
    total = 0.0
    for v in range(logw.shape[0]):
        lw = beta * logw[v]
        if lw < -30.0:
            continue
        w = math.exp(lw)
        total += w
        row = dist_m[v]
        acc[8] += w * min(row[cell], 1e4)
        for a in range(8):
            t = next_state[cell, a]
            if t >= 0:
                acc[a] += w * min(row[t], 1e4)
    for a in range(9):
        acc[a] = acc[a] / total if a == 8 or next_state[cell, a] >= 0 else np.inf


@numba.njit(cache=True)
def descent_move(logw: np.ndarray, beta: float, dist_m: np.ndarray, next_state: np.ndarray,
                 cell: int) -> int:
    """The allowed move whose cell has the least expected path distance to the victim
    (`descent_costs`), or 8 when `cell` itself has the least."""
    acc = np.empty(9)
    descent_costs(logw, beta, dist_m, next_state, cell, acc)
    best = 8
    for a in range(8):
        if acc[a] < acc[best] - 1e-9 * acc[8]:
            best = a
    return best


@numba.njit(cache=True)
def observe_step(logw: np.ndarray, shadow: np.ndarray, var: float, p: np.ndarray,
                 pred_row: np.ndarray, floor_dbm: float, step_db: float, bias_db: float,
                 z: float, rho: float, sens_dbm: float, params: np.ndarray,
                 cand_xy: np.ndarray, nbr: np.ndarray, x: float, y: float, radius_m: float,
                 declare_m: float, target: int, next_state: np.ndarray, step_m: np.ndarray,
                 dist_m: np.ndarray, cell: int, rising: bool, wall: bool,
                 descent: bool) -> tuple:
    """Fold a reading in, then: (new var, mass within `declare_m` of the drone, target
    candidate, belief state); the direction is `descent_move`'s when `descent`, else the
    target's. Any `z` is safe: `belief_update` censors one below `sens_dbm` and caps one above
    the physical maximum, and `normalise` never divides by zero."""
    var = belief_update(logw, shadow, var, pred_row, floor_dbm, step_db, bias_db, z, rho,
                        sens_dbm, params)
    normalise(logw, p)
    here, target, state = locate_step(logw, p, params, cand_xy, nbr, x, y, declare_m, target,
                                      next_state, step_m, dist_m, cell, rising, wall, descent)
    return var, here, target, state


@numba.njit(cache=True)
def locate_step(logw: np.ndarray, p: np.ndarray, params: np.ndarray, cand_xy: np.ndarray,
                nbr: np.ndarray, x: float, y: float, declare_m: float, target: int,
                next_state: np.ndarray, step_m: np.ndarray, dist_m: np.ndarray, cell: int,
                rising: bool, wall: bool, descent: bool) -> tuple:
    """The belief as seen from the drone at `cell` (x, y), without a new reading: (mass
    within `declare_m`, target candidate, belief state). `observe_step`'s second half, and
    all of a step in which a phone among several was not heard."""
    here = mass_near(p, cand_xy, x, y, declare_m)
    target, conf = target_mass(p, nbr, target, params[4])
    tx = cand_xy[target, 0] - x
    ty = cand_xy[target, 1] - y
    if descent:
        direction = descent_move(logw, params[7], dist_m, next_state, cell)
    elif tx * tx + ty * ty <= params[6] * params[6]:
        direction = 8
    else:
        direction = toward(next_state, step_m, dist_m[target], cell)
        if direction < 0:
            direction = 8
    return here, target, encode_belief(direction, conf, rising, wall)
