"""The pure search step: found, budget, greedy moves, setpoints, random replacement at walls."""

from __future__ import annotations

import math

import numpy as np
import pytest

from companion.policy import GridMeta, Observation, Policy, PolicyMeta
from companion.search.cell import SearchLimits, SearchProgress, next_decision


def tiny_policy(best_action: int = 2) -> Policy:
    """A 5 x 4 grid with take-off at cell (1, 1), plan (11, 21); every state prefers one action."""
    grid = GridMeta(origin_x=10.0, origin_y=20.0, spacing_m=1.0, nx=5, ny=4,
                    takeoff_x=11.0, takeoff_y=21.0)
    meta = PolicyMeta(encoder="cell", grid=grid, mission_name="tiny", mission_sha256="0" * 64,
                      antenna="directional", frequency_hz=2.4e9, threshold_dbm=-21.0,
                      algorithm="test", episodes=1, seed=0)
    q = np.zeros((grid.n_states, 8), dtype=np.float32)
    q[:, best_action] = 1.0
    return Policy(q=q, meta=meta)


LIMITS = SearchLimits(threshold_dbm=-21.0, max_steps=10)


def test_found_and_budget() -> None:
    p, rng = tiny_policy(), np.random.default_rng(0)
    assert next_decision(p, Observation(0, 0), -21.0, SearchProgress(), LIMITS, rng).kind == \
        "found"
    done = SearchProgress(steps=10)
    assert next_decision(p, Observation(0, 0), -50.0, done, LIMITS, rng).kind == "budget"


def test_greedy_move_setpoint_in_local_ned() -> None:
    p, rng = tiny_policy(best_action=1), np.random.default_rng(0)  # NE
    d = next_decision(p, Observation(0.04, -0.03), -60.0, SearchProgress(), LIMITS, rng)
    assert d.kind == "move" and d.action_name == "NE" and not d.random
    assert (d.north_m, d.east_m, d.yaw_deg) == (1.0, 1.0, 45.0)
    assert d.cell == p.grid.state(1, 1) and d.target_cell == p.grid.state(2, 2)
    assert d.state == d.cell  # the cell encoder's state is the navigation cell


def test_blocked_move_is_replaced_at_random_seeded() -> None:
    p = tiny_policy(best_action=2)
    progress = SearchProgress().blocked(2)
    picks = [next_decision(p, Observation(0, 0), -60.0, progress, LIMITS,
                           np.random.default_rng(seed)) for seed in range(40)]
    assert all(d.random and d.action != 2 for d in picks)
    assert len({d.action for d in picks}) > 3
    again = [next_decision(p, Observation(0, 0), -60.0, progress, LIMITS,
                           np.random.default_rng(seed)).action for seed in range(40)]
    assert again == [d.action for d in picks]


def test_progress_counts_metres_and_clears_blocks() -> None:
    prog = SearchProgress().blocked(3).arrived(1, 1.0).arrived(2, 1.0)
    assert prog.steps == 2 and prog.wall_blocks == 1 and not prog.blocked_here
    assert prog.path_m == pytest.approx(1.0 + math.sqrt(2.0))


def test_off_grid_and_stuck() -> None:
    p = tiny_policy(best_action=4)  # S, off the grid from row 0
    obs = Observation(-1.0, -1.0)  # cell (0, 0)
    d = next_decision(p, obs, -60.0, SearchProgress(), LIMITS, np.random.default_rng(0))
    assert d.random and d.action in (0, 1, 2)
    every = SearchProgress(blocked_here=frozenset({0, 1, 2}))
    assert next_decision(p, obs, -60.0, every, LIMITS, np.random.default_rng(0)).kind == "stuck"
