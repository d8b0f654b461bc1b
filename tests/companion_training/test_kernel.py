"""The JIT loop: its random stream, epsilon schedule, determinism, and equality with the
plain-Python textbook loop (same stream, so the Q-tables must agree bit for bit)."""

from __future__ import annotations

import numba  # noqa: E402  (after the project imports, which set numba up)
import numpy as np
import pytest
from training_support import make_mission, synthetic_map

from companion.training import SimWorld, TrainConfig, train
from companion.training.kernel import epsilon_at, run_episodes
from companion.training.reference import run_episodes_python
from companion.training.rng import SplitMix64, seed_state, sm_below, sm_uniform


def test_splitmix64_matches_the_published_stream() -> None:
    # SplitMix64 with seed 0: first outputs as in Vigna's reference implementation.
    r = SplitMix64(0)
    assert [r.next() for _ in range(3)] == [0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4,
                                            0x06C45D188009454F]


@numba.njit
def _draw(state: np.ndarray, n: int) -> np.ndarray:
    out = np.empty(n)
    for i in range(n):
        out[i] = sm_uniform(state) if i % 3 else sm_below(state, 4097)
    return out


@pytest.mark.parametrize("seed", [0, 1, 12345, -7, 2**63 + 5])
def test_jit_and_python_generators_agree(seed: int) -> None:
    state = np.array([seed_state(seed)], dtype=np.uint64)
    jit = _draw(state, 3000)
    r = SplitMix64(seed)
    py = np.array([r.uniform() if i % 3 else r.below(4097) for i in range(3000)])
    assert np.array_equal(jit, py)
    assert int(state[0]) == r.state
    assert (py[1::3] >= 0).all() and (py[1::3] < 1).all()
    assert set(np.unique(py[0::3])) <= set(range(4097))


def test_uniform_and_below_are_statistically_sound() -> None:
    r = SplitMix64(3)
    u = np.array([r.uniform() for _ in range(20000)])
    assert abs(u.mean() - 0.5) < 0.01
    counts = np.bincount([r.below(8) for _ in range(16000)], minlength=8)
    chi2 = ((counts - 2000) ** 2 / 2000).sum()
    assert chi2 < 24.3  # 99.9 % quantile, 7 degrees of freedom


def test_epsilon_schedule_is_linear_then_flat() -> None:
    assert epsilon_at(0, 1.0, 0.05, 20000) == 1.0
    assert epsilon_at(10000, 1.0, 0.05, 20000) == pytest.approx(0.525)
    assert epsilon_at(20000, 1.0, 0.05, 20000) == 0.05
    assert epsilon_at(29999, 1.0, 0.05, 20000) == 0.05
    assert epsilon_at(0, 1.0, 0.2, 0) == 0.2  # no decay: always the end value
    e = [epsilon_at(i, 0.9, 0.1, 100) for i in range(100)]
    assert np.allclose(np.diff(e), -0.008)


def _reference_run(world: SimWorld, cfg: TrainConfig, on_step=None):  # type: ignore[no-untyped-def]
    q = np.full((world.n_states, 8), cfg.q_init)
    starts = (world.search_starts() if cfg.starts == "random"
              else np.array([world.mission_start]))
    rss = world.rss if cfg.reading == "flown_heading" else world.start_rss[None, :]
    out = run_episodes_python(
        q, world.next_state, rss, world.rss, world.start_rss, world.threshold_dbm,
        world.step_len_m, starts, cfg.starts == "random", cfg.episodes, cfg.max_steps,
        cfg.alpha, cfg.gamma, cfg.epsilon_start, cfg.epsilon_end, cfg.epsilon_decay_episodes,
        cfg.found_bonus, cfg.step_cost_per_m, cfg.wall_penalty, cfg.learn_blocked,
        cfg.bootstrap_timeout, SplitMix64(cfg.seed), on_step=on_step)
    return q, out


@pytest.mark.parametrize("rx", ["omni", "directional"])
@pytest.mark.parametrize("algorithm", ["paper", "default"])
@pytest.mark.parametrize("starts", ["mission", "random"])
def test_jit_loop_equals_textbook_loop(rx: str, algorithm: str, starts: str) -> None:
    m = make_mission(walls=[{"from": [3, 0], "to": [3, 4]}], rx=rx)
    world = SimWorld.build(m, synthetic_map(m))
    cfg = TrainConfig.from_mission(m, algorithm=algorithm, starts=starts, episodes=150, seed=11)
    result = train(cfg, m, world=world, chunk_episodes=37)
    q_ref, (steps, returns, found, updates) = _reference_run(world, cfg)
    assert np.array_equal(result.policy.q, q_ref.astype(np.float32))
    assert result.steps.tolist() == steps
    assert result.returns.tolist() == returns
    assert result.found.tolist() == found
    assert result.updates == updates


def test_same_seed_same_table_bit_for_bit(wall_world: SimWorld) -> None:
    m = wall_world.mission
    cfg = TrainConfig.from_mission(m, episodes=400, starts="random", seed=5)
    a = train(cfg, m, world=wall_world)
    b = train(cfg, m, world=wall_world, chunk_episodes=1)
    assert a.policy.q.tobytes() == b.policy.q.tobytes()
    c = train(TrainConfig.from_mission(m, episodes=400, starts="random", seed=6), m,
              world=wall_world)
    assert a.policy.q.tobytes() != c.policy.q.tobytes()


def test_blocked_moves_are_replaced_by_allowed_ones(directional_world: SimWorld) -> None:
    world = directional_world
    free = world.grid.free.reshape(-1)
    seen = {"blocked": 0, "steps": 0}

    def on_step(s: int, chosen: int, a: int, s2: int) -> None:
        seen["steps"] += 1
        assert free[s] and free[s2]
        assert world.next_state[s, a] == s2
        if world.next_state[s, chosen] < 0:
            seen["blocked"] += 1
            assert a != chosen
        else:
            assert a == chosen

    for algorithm in ("paper", "default"):
        cfg = TrainConfig.from_mission(world.mission, algorithm=algorithm, starts="random",
                                       episodes=200, seed=2)
        _reference_run(world, cfg, on_step=on_step)
    assert seen["blocked"] > 50 and seen["steps"] > 1000


def test_paper_never_updates_blocked_actions(wall_world: SimWorld) -> None:
    m = wall_world.mission
    r = train(TrainConfig.from_mission(m, algorithm="paper", starts="random", episodes=300), m,
              world=wall_world)
    blocked = wall_world.next_state < 0
    assert (r.policy.q[blocked] == 0).all()
    assert r.blocks > 0
    d = train(TrainConfig.from_mission(m, starts="random", episodes=300), m, world=wall_world)
    free = wall_world.grid.free.reshape(-1)
    assert (d.policy.q[blocked & free[:, None]] < 0).any()


def test_kernel_counts_updates(wall_world: SimWorld) -> None:
    m = wall_world.mission
    cfg = TrainConfig.from_mission(m, algorithm="paper", episodes=50)
    r = train(cfg, m, world=wall_world)
    assert r.updates == int(r.steps.sum())  # paper: one update per step
    assert run_episodes.signatures  # compiled, not interpreted
