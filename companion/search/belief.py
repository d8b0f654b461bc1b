"""The belief: a posterior over candidate victim cells from the readings so far (numba).

Each reading z at cell d, heading h is compared with the plan model's prediction mu_v for every
candidate victim v. What the model leaves out is split in two (docs/DESIGN.md section 4's world has
both): a spatially correlated part, shadowing and the model's own error, which is the same for
readings taken close together, and a fast part, fading and receiver noise, new at each reading.
For every hypothesis v one scalar Kalman filter tracks the correlated residual along the flown
path (an AR(1) with correlation exp(-step / corr_m)), so twenty readings in one corridor count
as the evidence of one corridor, not of twenty independent looks. The log-likelihood of each
reading is the innovation's Gaussian density; a reading of "no signal" (below the receiver's
sensitivity) is censored: log Phi((sensitivity - mean) / sd). A reading below the sensitivity
(a receiver that reports one anyway) is censored the same way, one above `RSS_MAX_DBM` counts as
that maximum, so that no value, however absurd, empties the posterior.

Everything here works on plain arrays so that the training kernel (numba) and the searchers
(Python) run the very same functions.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from sar_common.radio_limits import RSS_MAX_DBM

__all__ = ["BeliefParams", "belief_update", "mass_near", "neighbour_table", "normalise",
           "target_mass"]


class BeliefParams:
    """Model-error settings of the likelihood (dB, metres) and the stop rule.

    The stop rule: the posterior mass within `declare_m` of the drone (default: three quarters
    of the found radius) reaches `p_stop` and the strongest of the last `recent` readings is
    within `near_db` of the found threshold (a confident belief far from any strong reading is
    a model error, not a find; the strongest of a few, so that one faded reading does not hold
    the drone where it is).
    The `belief` state says "here" within `here_m` of the target (None: the found radius), so
    the policy is led onto the target cell itself; another disc becomes the target when it
    holds `switch` times the current one's mass. The `descent` state weighs the hypotheses by
    the posterior to the power `beta`. Defaults measured on floorplan2, noisy (README)."""

    def __init__(self, *, shadow_db: float = 10.0, corr_m: float = 6.0, fast_db: float = 6.0,
                 p_stop: float = 0.8, switch: float = 2.0, near_db: float = 3.0,
                 declare_m: float | None = None, here_m: float | None = 0.5,
                 beta: float = 2.0, recent: int = 3) -> None:
        if (min(shadow_db, fast_db, corr_m, beta) <= 0 or not 0 < p_stop < 1 or switch < 1
                or (declare_m is not None and declare_m <= 0) or int(recent) != recent
                or recent < 1):
            raise ValueError("belief parameters: sigmas, corr_m, beta and declare_m > 0, "
                             "0 < p_stop < 1, switch >= 1, recent a whole number >= 1")
        self.shadow_db = shadow_db
        self.corr_m = corr_m
        self.fast_db = fast_db
        self.p_stop = p_stop
        self.switch = switch
        self.near_db = near_db
        self.declare_m = declare_m
        self.here_m = here_m
        self.beta = beta
        self.recent = int(recent)

    def as_array(self) -> np.ndarray:
        return np.array([self.shadow_db, self.corr_m, self.fast_db, self.p_stop, self.switch,
                         self.near_db, -1.0 if self.here_m is None else self.here_m,
                         self.beta, self.recent])

    def to_meta(self) -> dict[str, float | None]:
        return {"shadow_db": self.shadow_db, "corr_m": self.corr_m, "fast_db": self.fast_db,
                "p_stop": self.p_stop, "switch": self.switch, "near_db": self.near_db,
                "declare_m": self.declare_m, "here_m": self.here_m, "beta": self.beta,
                "recent": self.recent}


@numba.njit(cache=True)
def _log_phi(x: float) -> float:
    """log of the standard normal CDF, stable for very negative x."""
    if x > -30.0:
        return math.log(max(0.5 * math.erfc(-x / math.sqrt(2.0)), 1e-300))
    inv2 = 1.0 / (x * x)
    return (-0.5 * x * x - math.log(-x) - 0.5 * math.log(2.0 * math.pi)
            + math.log(1.0 - inv2 + 3.0 * inv2 * inv2))


@numba.njit(cache=True)
def belief_update(logw: np.ndarray, shadow: np.ndarray, var: float, pred_row: np.ndarray,
                  floor_dbm: float, step_db: float, bias_db: float, z: float, rho: float,
                  sens_dbm: float, params: np.ndarray) -> float:
    """Fold one reading into the belief in place; returns the new correlated variance.

    logw [V] log posterior; shadow [V] each hypothesis's correlated-residual mean; var its
    variance (the same for all); pred_row [V] uint8 codes of the plan model at the reading's
    cell and heading; z the reading (NaN: no signal); rho the correlation with the previous
    reading (0 for the first).
    """
    if z < sens_dbm:  # NaN compares false: stays no signal
        z = math.nan
    elif z > RSS_MAX_DBM:
        z = RSS_MAX_DBM
    s2 = params[0] * params[0]
    f2 = params[2] * params[2]
    var = rho * rho * var + s2 * (1.0 - rho * rho)
    total = var + f2
    sd = math.sqrt(total)
    gain = var / total
    best = -np.inf
    for v in range(logw.shape[0]):
        mu = floor_dbm + pred_row[v] * step_db + bias_db + rho * shadow[v]
        if math.isnan(z):
            logw[v] += _log_phi((sens_dbm - mu) / sd)
            shadow[v] = rho * shadow[v]
        else:
            y = z - mu
            logw[v] += -0.5 * y * y / total
            shadow[v] = rho * shadow[v] + gain * y
        if logw[v] > best:
            best = logw[v]
    for v in range(logw.shape[0]):
        logw[v] -= best
    if math.isnan(z):
        return var
    return (1.0 - gain) * var


@numba.njit(cache=True)
def normalise(logw: np.ndarray, out: np.ndarray) -> None:
    """out = exp(logw) / sum (the posterior); uniform, and logw reset, if no weight is left
    (a guard: `belief_update` keeps the best hypothesis at 0)."""
    total = 0.0
    for v in range(logw.shape[0]):
        out[v] = math.exp(logw[v]) if logw[v] > -700.0 else 0.0
        total += out[v]
    if not total > 0.0 or not math.isfinite(total):
        for v in range(logw.shape[0]):
            logw[v] = 0.0
            out[v] = 1.0 / logw.shape[0]
        return
    for v in range(logw.shape[0]):
        out[v] /= total


@numba.njit(cache=True)
def mass_near(p: np.ndarray, cand_xy: np.ndarray, x: float, y: float, radius_m: float) -> float:
    """Posterior mass of the candidates within `radius_m` (horizontal) of (x, y)."""
    r2 = (radius_m + 1e-9) ** 2
    m = 0.0
    for v in range(p.shape[0]):
        dx = cand_xy[v, 0] - x
        dy = cand_xy[v, 1] - y
        if dx * dx + dy * dy <= r2:
            m += p[v]
    return m


@numba.njit(cache=True)
def target_mass(p: np.ndarray, nbr: np.ndarray, current: int, switch: float) -> tuple:
    """The candidate whose found-radius disc holds the most mass, and that mass.

    The current target is kept unless another disc holds `switch` times its mass (hysteresis:
    the drone does not turn back and forth between two near-equal hypotheses).
    """
    best = -1.0
    best_v = 0
    cur_mass = -1.0
    for v in range(nbr.shape[0]):
        m = 0.0
        for k in range(nbr.shape[1]):
            j = nbr[v, k]
            if j < 0:
                break
            m += p[j]
        if m > best:
            best = m
            best_v = v
        if v == current:
            cur_mass = m
    if current >= 0 and cur_mass * switch >= best:
        return current, cur_mass
    return best_v, best


def neighbour_table(cand_xy: np.ndarray, radius_m: float) -> np.ndarray:
    """[V, K] indices of the candidates within `radius_m` of each candidate, -1 padded."""
    lists: list[np.ndarray] = []
    r2 = (radius_m + 1e-9) ** 2
    for start in range(0, len(cand_xy), 512):
        block = cand_xy[start:start + 512]
        d2 = ((block[:, None, :] - cand_xy[None, :, :]) ** 2).sum(axis=2)
        lists.extend(np.flatnonzero(row <= r2) for row in d2)
    k = max(len(x) for x in lists)
    out = np.full((len(lists), k), -1, dtype=np.int64)
    for i, x in enumerate(lists):
        out[i, :len(x)] = x
    return out
