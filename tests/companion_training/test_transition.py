"""The one transition function (`companion.world.transition`): compiled equals interpreted on
every cell, action and action set; it agrees with the move table, the grid and the action table;
and the kernel sized by an encoder's states equals the textbook loop with the same states."""

from __future__ import annotations

import numpy as np
import pytest
from training_support import make_mission, synthetic_map

from companion.policy import CellEncoder, GridMeta, Observation
from companion.training import SimWorld, TrainConfig
from companion.training.kernel import run_episodes
from companion.training.reference import run_episodes_python
from companion.training.rng import SplitMix64, seed_state
from companion.world import transition as tr
from sar_common.actions import ACTION_DXDY, step_length_m


def test_action_table_is_sar_commons() -> None:
    assert list(zip(tr._DX, tr._DY, strict=True)) == list(ACTION_DXDY)
    for a in range(8):
        assert tr.step_length_m(a, 0.7) == step_length_m(a, 0.7)
        assert tr.step_length_m.py_func(a, 0.7) == step_length_m(a, 0.7)


def test_action_sets_compiled_equal_interpreted() -> None:
    for mask in range(256):
        n = tr.action_count(mask)
        assert n == tr.action_count.py_func(mask) == bin(mask).count("1")
        members = [a for a in range(8) if mask >> a & 1]
        for k in range(n + 1):
            want = members[k] if k < n else -1
            assert tr.nth_action(mask, k) == tr.nth_action.py_func(mask, k) == want
        for refused in (0, 1, 0b10100101, 255):
            left = [a for a in members if not refused >> a & 1]
            for k in range(len(left)):
                assert tr.replacement(mask, refused, k) == left[k]
                assert tr.replacement.py_func(mask, refused, k) == left[k]


def test_moves_readings_and_found_on_every_cell(directional_world: SimWorld) -> None:
    w = directional_world
    nxt = w.next_state
    ny, nx = w.grid.spec.shape
    meta = GridMeta(origin_x=0.0, origin_y=0.0, spacing_m=1.0, nx=nx, ny=ny, takeoff_x=0.0,
                    takeoff_y=0.0)
    blocked = 0
    for c in range(w.n_states):
        allowed = tr.allowed_actions(nxt, c)
        assert allowed == tr.allowed_actions.py_func(nxt, c)
        on_grid = tr.on_grid_actions(nx, ny, c)
        assert on_grid == tr.on_grid_actions.py_func(nx, ny, c)
        assert allowed & ~on_grid == 0  # the move table never leaves the grid
        for a in range(8):
            assert tr.move(nxt, c, a) == tr.move.py_func(nxt, c, a) == nxt[c, a]
            assert bool(allowed >> a & 1) == (nxt[c, a] >= 0)
            assert bool(on_grid >> a & 1) == (meta.neighbour(c, a) is not None)
            blocked += nxt[c, a] < 0
            r = tr.reading(w.rss, a, c)
            assert r == tr.reading.py_func(w.rss, a, c) == w.rss[a % w.n_headings, c]
            assert tr.is_found(w.rss, a, c, w.threshold_dbm) == (r >= w.threshold_dbm)
    assert blocked > 0 and w.n_headings == 8


def test_cell_encoder_keeps_no_history() -> None:
    grid = GridMeta(origin_x=1.0, origin_y=2.0, spacing_m=1.0, nx=4, ny=3, takeoff_x=1.0,
                    takeoff_y=2.0)
    enc = CellEncoder(grid)
    enc.reset()
    obs = Observation(north_m=1.0, east_m=2.0, rss_dbm=-50.0, heading_deg=90.0)
    assert enc.update(obs) == enc.encode(obs) == grid.state(1, 2) == grid.cell_at_ned(1.0, 2.0)
    assert enc.cell_states().tolist() == list(range(12))


@pytest.mark.parametrize("algorithm", ["paper", "default"])
def test_kernel_sized_by_the_encoder_equals_textbook_loop(algorithm: str) -> None:
    """A coarser state (two cells per state): the table has the encoder's rows, not the
    grid's, and the JIT loop still equals the textbook loop bit for bit."""
    m = make_mission(walls=[{"from": [3, 0], "to": [3, 4]}], rx="directional")
    w = SimWorld.build(m, synthetic_map(m))
    cfg = TrainConfig.from_mission(m, algorithm=algorithm, starts="random", episodes=120,
                                   seed=3)
    cell_state = np.arange(w.n_states, dtype=np.int64) // 2
    n_states = int(cell_state.max()) + 1
    starts = w.search_starts()
    q_jit = np.full((n_states, 8), cfg.q_init)
    q_py = q_jit.copy()
    n = cfg.episodes
    steps, ret = np.zeros(n, np.int32), np.zeros(n)
    found, counters = np.zeros(n, np.bool_), np.zeros(2, np.int64)
    rng_state = np.array([seed_state(cfg.seed)], dtype=np.uint64)
    args = (w.threshold_dbm, w.step_len_m, starts, True)
    hyper = (cfg.max_steps, cfg.alpha, cfg.gamma, cfg.epsilon_start, cfg.epsilon_end,
             cfg.epsilon_decay_episodes, cfg.found_bonus, cfg.step_cost_per_m, cfg.wall_penalty,
             cfg.learn_blocked, cfg.bootstrap_timeout)
    run_episodes(q_jit, w.next_state, cell_state, w.rss, w.rss, w.start_rss, *args, 0, n,
                 *hyper, rng_state, steps, ret, found, counters)
    py_steps, py_ret, py_found, updates = run_episodes_python(
        q_py, w.next_state, w.rss, w.rss, w.start_rss, *args, n, *hyper, SplitMix64(cfg.seed),
        cell_state=cell_state)
    assert q_jit.shape == (n_states, 8) and n_states < w.n_states
    assert np.array_equal(q_jit, q_py)
    assert steps.tolist() == py_steps and ret.tolist() == py_ret
    assert found.tolist() == py_found and int(counters[0]) == updates
    assert int(counters[1]) > 0  # some moves were blocked and replaced
