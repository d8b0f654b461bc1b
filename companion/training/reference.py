"""The same Q-learning as `kernel.run_episodes`, as the plain textbook Python loop.

It exists for two reasons: the differential test (the JIT loop must equal this one bit for bit
on the same random stream) and the speed benchmark's baseline (`bench/bench_train.py`). It is
written the way a Q-learning tutorial would write it, one Python statement per idea; the step
rules are the same functions as the kernel's (`companion.world.transition`), called from Python.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from companion.training.rng import SplitMix64
from companion.world.transition import (
    action_count,
    allowed_actions,
    is_found,
    move,
    reading,
    replacement,
)

__all__ = ["run_episodes_python"]


def run_episodes_python(q: np.ndarray, next_state: np.ndarray, rss: np.ndarray,
                        rss_found: np.ndarray, start_rss: np.ndarray, threshold_dbm: float,
                        step_len_m: np.ndarray, starts: np.ndarray, random_starts: bool,
                        episodes: int, max_steps: int, alpha: float, gamma: float,
                        eps_start: float, eps_end: float, decay_episodes: int, found_bonus: float,
                        step_cost_per_m: float, wall_penalty: float, learn_blocked: bool,
                        bootstrap_timeout: bool, rng: SplitMix64,
                        on_step: Callable[[int, int, int, int], None] | None = None,
                        cell_state: np.ndarray | None = None,
                        ) -> tuple[list[int], list[float], list[bool], int]:
    """Train `q` (float64 [S, 8]) in place; return steps, returns, found per episode, updates.

    `on_step(c, chosen, a, c2)`, if given, sees every move: the action chosen, the action
    flown (different when the chosen one was blocked) and the cells before and after.
    `cell_state` [C] is the policy state of each navigation cell (default: the cell itself).
    """
    if cell_state is None:
        cell_state = np.arange(next_state.shape[0])
    all_steps, all_returns, all_found = [], [], []
    updates = 0
    for episode in range(episodes):
        if decay_episodes <= 0 or episode >= decay_episodes:
            epsilon = eps_end
        else:
            epsilon = eps_start + (eps_end - eps_start) * (episode / decay_episodes)
        c = int(starts[rng.below(len(starts))]) if random_starts else int(starts[0])
        s = int(cell_state[c])
        prev = float(start_rss[c])
        found = prev >= threshold_dbm
        ret, steps = 0.0, 0
        while not found and steps < max_steps:
            # Choose a with the epsilon-greedy policy (uniform() is drawn at every step).
            a = rng.below(8) if rng.uniform() < epsilon else int(np.argmax(q[s]))
            # Take it; a move into a wall is replaced by a random other allowed action.
            chosen = a
            c2 = move(next_state, c, a)
            if c2 < 0:
                if learn_blocked:
                    q[s, a] = (1.0 - alpha) * q[s, a] + alpha * (-wall_penalty
                                                                 + gamma * float(np.max(q[s])))
                    updates += 1
                options, refused = allowed_actions(next_state, c), 1 << a
                a = replacement(options, refused, rng.below(action_count(options & ~refused)))
                c2 = move(next_state, c, a)
            if on_step is not None:
                on_step(c, chosen, a, c2)
            # Reward: the change of the reading, plus the options.
            now = reading(rss, a, c2)
            r = now - prev - step_cost_per_m * float(step_len_m[a])
            steps += 1
            found = is_found(rss_found, a, c2, threshold_dbm)
            s2 = int(cell_state[c2])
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
            prev = now
            c, s = c2, s2
        all_steps.append(steps)
        all_returns.append(ret)
        all_found.append(found)
    return all_steps, all_returns, all_found, updates
