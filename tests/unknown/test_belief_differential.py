"""The numba belief against a textbook per-hypothesis Kalman filter written from the formulas."""

from __future__ import annotations

import math

import numpy as np
from scipy.stats import norm  # type: ignore[import-untyped]

from companion.search.belief import BeliefParams, belief_update
from sar_common.radio_limits import RSS_MAX_DBM


def textbook(pred_dbm: np.ndarray, readings: list[float], rhos: list[float], sens: float,
             params: BeliefParams) -> np.ndarray:
    """Log posterior (up to a constant) of every hypothesis: for hypothesis v the residual
    r_t = z_t - mu_t(v) = s_t + e_t with s_t = rho_t s_{t-1} + w_t (AR(1), stationary variance
    shadow^2) and e_t white (fast^2); a no-signal reading contributes P(z < sensitivity), and
    so does a reading below the sensitivity (a receiver cannot measure it); a reading above
    RSS_MAX_DBM counts as that maximum."""
    out = np.zeros(pred_dbm.shape[1])
    q2, f2 = params.shadow_db ** 2, params.fast_db ** 2
    for v in range(pred_dbm.shape[1]):
        m, var, ll = 0.0, 0.0, 0.0
        for t, (z, rho) in enumerate(zip(readings, rhos, strict=True)):
            m, var = rho * m, rho * rho * var + q2 * (1 - rho * rho)
            s = var + f2
            mu = pred_dbm[t, v] + m
            z = min(z, RSS_MAX_DBM)
            if math.isnan(z) or z < sens:
                ll += norm.logcdf((sens - mu) / math.sqrt(s))
            else:
                ll += -0.5 * (z - mu) ** 2 / s
                k = var / s
                m, var = m + k * (z - mu), (1 - k) * var
        out[v] = ll
    return out - out.max()


def test_numba_belief_equals_the_textbook_filter() -> None:
    rng = np.random.default_rng(4)
    params = BeliefParams()
    n_v, n_t = 40, 25
    codes = rng.integers(1, 200, size=(n_t, n_v)).astype(np.uint8)
    floor, step, bias, sens = -105.0, 0.5, 1.5, -95.0
    pred = floor + codes * step + bias
    readings = list(pred[:, 7] + rng.normal(0, 6, n_t))
    readings[5] = math.nan          # a no-signal reading
    readings[11] = math.nan
    readings[14] = sens - 4.0       # below the sensitivity: no signal too
    readings[17] = 1e9              # absurd: the physical maximum
    rhos = [0.0] + list(np.exp(-rng.uniform(0.5, 3.0, n_t - 1) / params.corr_m))
    rhos[9] = 1.0                   # a reading at the same place (a blocked move)
    logw, shadow, var = np.zeros(n_v), np.zeros(n_v), 0.0
    for t in range(n_t):
        var = belief_update(logw, shadow, var, codes[t], floor, step, bias, readings[t],
                            rhos[t], sens, params.as_array())
    want = textbook(pred, readings, rhos, sens, params)
    assert np.allclose(logw, want, atol=1e-9)
    assert int(np.argmax(logw)) == 7
