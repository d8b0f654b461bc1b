"""The same Q-learning as `kernel.run_episodes`, as the plain textbook Python loop.

It exists for two reasons: the differential test (the JIT loop must equal this one bit for bit
on the same random stream) and the speed benchmark's baseline (`bench/bench_train.py`). It is
written the way a Q-learning tutorial would write it, one Python statement per idea.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from companion.training.rng import SplitMix64

__all__ = ["run_episodes_python"]


def run_episodes_python(q: np.ndarray, next_state: np.ndarray, rss: np.ndarray,
                        rss_found: np.ndarray, start_rss: np.ndarray, threshold_dbm: float,
                        step_len_m: np.ndarray, starts: np.ndarray, random_starts: bool,
                        episodes: int, max_steps: int, alpha: float, gamma: float,
                        eps_start: float, eps_end: float, decay_episodes: int, found_bonus: float,
                        step_cost_per_m: float, wall_penalty: float, learn_blocked: bool,
                        bootstrap_timeout: bool, rng: SplitMix64,
                        on_step: Callable[[int, int, int, int], None] | None = None,
                        ) -> tuple[list[int], list[float], list[bool], int]:
    """Train `q` (float64 [S, 8]) in place; return steps, returns, found per episode, updates.

    `on_step(s, chosen, a, s2)`, if given, sees every move: the action chosen, the action
    flown (different when the chosen one was blocked) and the cells before and after.
    """
    n_headings = rss.shape[0]
    all_steps, all_returns, all_found = [], [], []
    updates = 0
    for episode in range(episodes):
        if decay_episodes <= 0 or episode >= decay_episodes:
            epsilon = eps_end
        else:
            epsilon = eps_start + (eps_end - eps_start) * (episode / decay_episodes)
        s = int(starts[rng.below(len(starts))]) if random_starts else int(starts[0])
        prev = float(start_rss[s])
        found = prev >= threshold_dbm
        ret, steps = 0.0, 0
        while not found and steps < max_steps:
            # Choose a with the epsilon-greedy policy (uniform() is drawn at every step).
            a = rng.below(8) if rng.uniform() < epsilon else int(np.argmax(q[s]))
            # Take it; a move into a wall is replaced by a random other allowed action.
            chosen = a
            s2 = int(next_state[s, a])
            if s2 < 0:
                if learn_blocked:
                    q[s, a] = (1.0 - alpha) * q[s, a] + alpha * (-wall_penalty
                                                                 + gamma * float(np.max(q[s])))
                    updates += 1
                others = [b for b in range(8) if b != a and next_state[s, b] >= 0]
                a = others[rng.below(len(others))]
                s2 = int(next_state[s, a])
            if on_step is not None:
                on_step(s, chosen, a, s2)
            # Reward: the change of the reading, plus the options.
            reading = float(rss[a % n_headings, s2])
            r = reading - prev - step_cost_per_m * float(step_len_m[a])
            steps += 1
            found = bool(rss_found[a % rss_found.shape[0], s2] >= threshold_dbm)
            if found:
                r += found_bonus
                target = r
            elif steps >= max_steps and not bootstrap_timeout:
                target = r
            else:
                target = r + gamma * float(np.max(q[s2]))
            q[s, a] = (1.0 - alpha) * q[s, a] + alpha * target
            updates += 1
            ret += r
            prev = reading
            s = s2
        all_steps.append(steps)
        all_returns.append(ret)
        all_found.append(found)
    return all_steps, all_returns, all_found, updates
