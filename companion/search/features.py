"""The `belief` state encoder and the per-reading step shared by training and flight (numba).

A state is built only from what the drone has observed (its readings folded into the belief,
the wall it met, its place on the plan), never from the victim's position:

    direction  9  the first move of a shortest path to the belief's target (the candidate whose
                  found-radius disc holds the most mass), or "here" within that disc
    confidence 3  that disc's mass: < 0.25, < 0.6, >= 0.6
    trend      2  the last reading rose above the one before (no signal counts as the floor)
    wall       2  the last move was stopped by a wall

9 x 3 x 2 x 2 = 108 states. The `reactive` encoder, the candidate without a belief, uses the
reading level (6 bands), the trend (2), the heading (8) and the wall flag (2): 192 states.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from companion.search.belief import belief_update, mass_near, normalise, target_mass
from companion.search.paths import toward

__all__ = ["ENCODERS", "N_STATES", "declares", "encode_belief", "encode_reactive",
           "observe_step"]

N_STATES = {"belief": 108, "reactive": 192}
ENCODERS = tuple(N_STATES)
_CONF = (0.25, 0.6)


@numba.njit(cache=True)
def declares(here: float, z: float, threshold_dbm: float, params: np.ndarray) -> bool:
    """The stop rule (see `BeliefParams`): enough mass here and a strong enough reading."""
    return here >= params[3] and not math.isnan(z) and z >= threshold_dbm - params[5]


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
def observe_step(logw: np.ndarray, shadow: np.ndarray, var: float, p: np.ndarray,
                 pred_row: np.ndarray, floor_dbm: float, step_db: float, bias_db: float,
                 z: float, rho: float, sens_dbm: float, params: np.ndarray,
                 cand_xy: np.ndarray, nbr: np.ndarray, x: float, y: float, radius_m: float,
                 declare_m: float, target: int, next_state: np.ndarray, step_m: np.ndarray,
                 dist_m: np.ndarray, cell: int, rising: bool, wall: bool) -> tuple:
    """Fold a reading in, then: (new var, mass within `declare_m` of the drone, target
    candidate, belief state)."""
    var = belief_update(logw, shadow, var, pred_row, floor_dbm, step_db, bias_db, z, rho,
                        sens_dbm, params)
    normalise(logw, p)
    here = mass_near(p, cand_xy, x, y, declare_m)
    target, conf = target_mass(p, nbr, target, params[4])
    tx = cand_xy[target, 0] - x
    ty = cand_xy[target, 1] - y
    if tx * tx + ty * ty <= params[6] * params[6]:
        direction = 8
    else:
        direction = toward(next_state, step_m, dist_m[target], cell)
        if direction < 0:
            direction = 8
    return var, here, target, encode_belief(direction, conf, rising, wall)
