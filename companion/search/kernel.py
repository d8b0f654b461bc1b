"""The Q-learning loop over random victims (numba, nopython, cached on disk).

Tabular Q-learning as the paper's Algorithm 1 (epsilon-greedy, the update
Q(s,a) <- (1-alpha) Q(s,a) + alpha [r + gamma max_a' Q(s',a')]), with a victim drawn per
episode and the state read from the belief the drone builds in flight (`observe_step`, the very
function the flying `QSearcher` calls). The drone knows the plan, so it only picks moves the
plan allows (a move into a wall never happens here; in flight a blocked move sets the wall bit).

The training world: the plan model's mean for the drawn victim, plus a correlated shadowing
drawn along the flown path (AR(1), `truth[0]` dB, `truth[1]` m) and a fast part (`truth[2]` dB)
per reading; below the sensitivity a reading is "no signal". Reward per move: `rss_weight`
times the RSS difference in dB (the paper's term; no signal counts as the sensitivity), plus
`shaping` times the path metres gained toward the victim (training may use the truth, the state
never does); a declaration ends the episode with +`bonus` (within the found radius) or
-`penalty` (a false find).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from companion.search.features import declares, encode_reactive, observe_step, push_reading
from companion.training.kernel import epsilon_at
from companion.training.rng import sm_below, sm_uniform

__all__ = ["choose", "run_unknown_episodes"]


@numba.njit(cache=True)
def _normal(rng_state: np.ndarray) -> float:
    u1 = max(sm_uniform(rng_state), 1e-300)
    u2 = sm_uniform(rng_state)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@numba.njit(cache=True)
def _best_allowed(q: np.ndarray, s: int, next_state: np.ndarray, cell: int) -> tuple:
    best = -np.inf
    best_a = -1
    for a in range(8):
        if next_state[cell, a] >= 0 and q[s, a] > best:
            best = q[s, a]
            best_a = a
    return best_a, best


@numba.njit(cache=True)
def choose(q: np.ndarray, s: int, next_state: np.ndarray, cell: int, visits: np.ndarray,
           tabu: float) -> int:
    """The greedy move: the best Q among the allowed moves, less `tabu` per earlier visit of
    the cell it leads to (so a deterministic policy does not circle where the belief is
    flat); ties go to the lowest action. -1 when no move is allowed."""
    best = -np.inf
    best_a = -1
    for a in range(8):
        t = next_state[cell, a]
        if t >= 0:
            v = q[s, a] - tabu * visits[t]
            if v > best:
                best = v
                best_a = a
    return best_a


@numba.njit(cache=True)
def run_unknown_episodes(q: np.ndarray, pred: np.ndarray, floor_dbm: float, step_db: float,
                         bias_db: float, next_state: np.ndarray, step_m: np.ndarray,
                         xy: np.ndarray, cand_xy: np.ndarray, nbr: np.ndarray,
                         dist_m: np.ndarray, victims: np.ndarray, start: int,
                         params: np.ndarray, radius_m: float, declare_m: float,
                         sens_dbm: float, threshold_dbm: float, truth: np.ndarray,
                         encoder: int, ep_from: int, ep_to: int, ep_total: int,
                         max_steps: int, alpha: float, gamma: float, eps_start: float,
                         eps_end: float, decay_episodes: int, rss_weight: float,
                         shaping: float, bonus: float, penalty: float, tabu: float,
                         rng_state: np.ndarray,
                         out_steps: np.ndarray, out_outcome: np.ndarray) -> None:
    """Run episodes [ep_from, ep_to); out_outcome[ep] is 1 found, -1 false find, 0 neither.

    `victims` are candidate indices a victim may be drawn from; `encoder` 0 belief, 1 reactive,
    2 descent (`ENCODERS`' order); epsilon decays over `ep_total` episodes' schedule
    (`decay_episodes`).
    """
    n_cand = cand_xy.shape[0]
    n_head = pred.shape[1]
    logw = np.zeros(n_cand)
    shadow = np.zeros(n_cand)
    p = np.zeros(n_cand)
    visits = np.zeros(next_state.shape[0], dtype=np.int64)
    recent = np.empty(int(params[8]))
    for ep in range(ep_from, ep_to):
        eps = epsilon_at(ep, eps_start, eps_end, decay_episodes)
        v = victims[sm_below(rng_state, victims.shape[0])]
        vx = cand_xy[v, 0]
        vy = cand_xy[v, 1]
        for k in range(n_cand):
            logw[k] = 0.0
            shadow[k] = 0.0
        var = 0.0
        cell = start
        visits[:] = 0
        visits[cell] = 1
        heading = 0
        s_true = truth[0] * _normal(rng_state)
        mu = floor_dbm + pred[cell, heading, v] * step_db + bias_db
        z = mu + s_true + truth[2] * _normal(rng_state)
        if pred[cell, heading, v] == 0 or z < sens_dbm:
            z = math.nan
        level = sens_dbm if math.isnan(z) else z
        recent[:] = math.nan
        z_best = push_reading(recent, z)
        var, here, target, state = observe_step(
            logw, shadow, var, p, pred[cell, heading % n_head], floor_dbm, step_db, bias_db,
            z, 0.0, sens_dbm, params, cand_xy, nbr, xy[cell, 0], xy[cell, 1], radius_m,
            declare_m, -1, next_state, step_m, dist_m, cell, False, False, encoder == 2)
        if encoder == 1:
            state = encode_reactive(z, threshold_dbm, False, heading, False)
        ps = -1
        pa = -1
        pr = 0.0
        steps = 0
        outcome = 0
        while True:
            if declares(here, z_best, threshold_dbm, params):
                dx = xy[cell, 0] - vx
                dy = xy[cell, 1] - vy
                hit = dx * dx + dy * dy <= (radius_m + 1e-9) ** 2
                outcome = 1 if hit else -1
                if ps >= 0:
                    tgt = pr + (bonus if hit else -penalty)
                    q[ps, pa] = (1.0 - alpha) * q[ps, pa] + alpha * tgt
                break
            if ps >= 0:
                if steps >= max_steps:
                    q[ps, pa] = (1.0 - alpha) * q[ps, pa] + alpha * pr
                    break
                _a, nxt = _best_allowed(q, state, next_state, cell)
                q[ps, pa] = (1.0 - alpha) * q[ps, pa] + alpha * (pr + gamma * nxt)
            elif steps >= max_steps:
                break
            # choose among the moves the plan allows
            u = sm_uniform(rng_state)
            if u < eps:
                n_ok = 0
                for b in range(8):
                    if next_state[cell, b] >= 0:
                        n_ok += 1
                if n_ok == 0:
                    break
                k = sm_below(rng_state, n_ok)
                a = -1
                for b in range(8):
                    if next_state[cell, b] >= 0:
                        if k == 0:
                            a = b
                            break
                        k -= 1
            else:
                a = choose(q, state, next_state, cell, visits, tabu)
                if a < 0:
                    break
            s_before = state
            nxt_cell = next_state[cell, a]
            rho_t = math.exp(-step_m[a] / truth[1])
            s_true = rho_t * s_true + math.sqrt(1.0 - rho_t * rho_t) * truth[0] * \
                _normal(rng_state)
            code = pred[nxt_cell, a % n_head, v]
            z2 = floor_dbm + code * step_db + bias_db + s_true + truth[2] * _normal(rng_state)
            if code == 0 or z2 < sens_dbm:
                z2 = math.nan
            level2 = sens_dbm if math.isnan(z2) else z2
            z_best = push_reading(recent, z2)
            r = rss_weight * (level2 - level) + shaping * (dist_m[v, cell] - dist_m[v, nxt_cell])
            rising = level2 > level
            rho = math.exp(-step_m[a] / params[1])
            var, here, target, state = observe_step(
                logw, shadow, var, p, pred[nxt_cell, a % n_head], floor_dbm, step_db, bias_db,
                z2, rho, sens_dbm, params, cand_xy, nbr, xy[nxt_cell, 0], xy[nxt_cell, 1],
                radius_m, declare_m, target, next_state, step_m, dist_m, nxt_cell, rising,
                False, encoder == 2)
            if encoder == 1:
                state = encode_reactive(z2, threshold_dbm, rising, a, False)
            ps = s_before
            pa = a
            pr = r
            cell = nxt_cell
            visits[cell] += 1
            z = z2
            level = level2
            steps += 1
        out_steps[ep] = steps
        out_outcome[ep] = outcome

