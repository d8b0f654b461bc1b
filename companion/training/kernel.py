"""The JIT-compiled Q-learning loop (numba, nopython, cached on disk).

One call runs episodes [ep_from, ep_to) in place on the Q-table and the generator state, so the
caller can run the 30000 episodes in chunks (for a progress bar) and get the same table bit for
bit as in one call. The step is Algorithm 1 of the paper with the options of
`companion.training.config` (all off for `paper`); the step rules (move table, replacement of a
blocked move, reading, found test) are `companion.world.transition`'s, shared with the reference
loop, the evaluation and the flight. The drone moves between navigation cells; the Q-table is
indexed by the policy state `cell_state[cell]` (the encoder's, sized by it: the `cell` encoder's
is the identity). `companion.training.reference` is the same algorithm as a plain textbook
Python loop, drawing the same random numbers in the same order:

    per step: u = uniform()                      (always drawn)
              a = below(8) if u < epsilon else first argmax Q[s]
              if a is blocked: k = below(n other allowed actions); a = the k-th of them
    per episode (random starts only): start = starts[below(len(starts))]
"""

from __future__ import annotations

import numba
import numpy as np

from companion.training.rng import sm_below, sm_uniform
from companion.world.transition import (
    action_count,
    allowed_actions,
    is_found,
    move,
    reading,
    replacement,
)

__all__ = ["epsilon_at", "run_episodes"]


@numba.njit(cache=True)
def epsilon_at(episode: int, eps_start: float, eps_end: float, decay_episodes: int) -> float:
    """Linear decay from eps_start (episode 0) to eps_end (episode decay_episodes and after)."""
    if decay_episodes <= 0 or episode >= decay_episodes:
        return eps_end
    return eps_start + (eps_end - eps_start) * (episode / decay_episodes)


@numba.njit(cache=True)
def run_episodes(q: np.ndarray, next_state: np.ndarray, cell_state: np.ndarray, rss: np.ndarray,
                 rss_found: np.ndarray, start_rss: np.ndarray, threshold_dbm: float,
                 step_len_m: np.ndarray, starts: np.ndarray, random_starts: bool, ep_from: int,
                 ep_to: int, max_steps: int, alpha: float, gamma: float, eps_start: float,
                 eps_end: float, decay_episodes: int, found_bonus: float,
                 step_cost_per_m: float, wall_penalty: float, learn_blocked: bool,
                 bootstrap_timeout: bool, rng_state: np.ndarray, out_steps: np.ndarray,
                 out_return: np.ndarray, out_found: np.ndarray, counters: np.ndarray) -> None:
    """Run episodes [ep_from, ep_to); fill out_* at those indices; counters += (updates, blocks).

    q: float64 [S, 8], S the encoder's states, updated in place. next_state: int64 [C, 8], the
    move table of the C navigation cells, -1 where a move is blocked. cell_state: int64 [C], the
    policy state of each cell. rss: float64 [H, C], the reading of the reward's RSS term after
    flying action a into cell c is rss[a % H, c]; rss_found: float64 [Hf, C], likewise the
    reading tested against the found threshold. start_rss: float64 [C], the reading at an
    episode's start cell (used for both). starts: int64, start cells. rng_state: uint64 [1].
    """
    n_starts = starts.shape[0]
    updates = 0
    blocks = 0
    for ep in range(ep_from, ep_to):
        eps = epsilon_at(ep, eps_start, eps_end, decay_episodes)
        c = starts[sm_below(rng_state, n_starts)] if random_starts else starts[0]
        s = cell_state[c]
        prev = start_rss[c]
        ret = 0.0
        found = prev >= threshold_dbm
        steps = 0
        while not found and steps < max_steps:
            u = sm_uniform(rng_state)
            if u < eps:
                a = sm_below(rng_state, 8)
            else:
                a = 0
                best = q[s, 0]
                for b in range(1, 8):
                    if q[s, b] > best:
                        best = q[s, b]
                        a = b
            c2 = move(next_state, c, a)
            if c2 < 0:
                blocks += 1
                if learn_blocked:
                    # The attempt bumps the wall and the drone stays at c.
                    here = q[s, 0]
                    for b in range(1, 8):
                        if q[s, b] > here:
                            here = q[s, b]
                    q[s, a] = (1.0 - alpha) * q[s, a] + alpha * (-wall_penalty + gamma * here)
                    updates += 1
                options = allowed_actions(next_state, c)
                refused = 1 << a
                a = replacement(options, refused,
                                sm_below(rng_state, action_count(options & ~refused)))
                c2 = move(next_state, c, a)
            now = reading(rss, a, c2)
            r = now - prev - step_cost_per_m * step_len_m[a]
            steps += 1
            found = is_found(rss_found, a, c2, threshold_dbm)
            s2 = cell_state[c2]
            if found:
                r += found_bonus
                target = r
            elif steps >= max_steps and not bootstrap_timeout:
                target = r
            else:
                nxt = q[s2, 0]
                for b in range(1, 8):
                    if q[s2, b] > nxt:
                        nxt = q[s2, b]
                target = r + gamma * nxt
            q[s, a] = (1.0 - alpha) * q[s, a] + alpha * target
            updates += 1
            ret += r
            prev = now
            c = c2
            s = s2
        out_steps[ep] = steps
        out_return[ep] = ret
        out_found[ep] = found
    counters[0] += updates
    counters[1] += blocks
