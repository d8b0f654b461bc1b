"""Training speed: the JIT Q-learning loop vs the plain textbook Python loop, one core.

    .venv/bin/python bench/bench_train.py [--mission missions/floorplan1.yaml] [--runs 5]

Runs the full 30000 episodes of the mission with the numba kernel (several times; median),
then the same algorithm as the textbook Python loop (companion.training.reference) on the first
episodes only (a shorter budget), in the same process, and prints wall time, Q-updates per
second and the ratio. JIT compilation is excluded from the timings and reported apart (cold
compile, and loading the on-disk cache). The Python run draws the same random stream, so its
Q-table must equal the JIT's after the same episodes: checked and printed.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from companion.training import SimWorld, TrainConfig, train  # noqa: E402
from companion.training.kernel import run_episodes  # noqa: E402
from companion.training.reference import run_episodes_python  # noqa: E402
from companion.training.rng import SplitMix64  # noqa: E402
from rf_world.mission import load_mission  # noqa: E402


def _python_run(world: SimWorld, cfg: TrainConfig, episodes: int) -> tuple[float, int, np.ndarray]:
    q = np.full((world.n_states, 8), cfg.q_init)
    starts = world.search_starts() if cfg.starts == "random" else np.array([world.mission_start])
    rss = world.rss if cfg.reading == "flown_heading" else world.start_rss[None, :]
    t0 = time.perf_counter()
    *_, updates = run_episodes_python(
        q, world.next_state, rss, world.rss, world.start_rss, world.threshold_dbm,
        world.step_len_m, starts, cfg.starts == "random", episodes, cfg.max_steps, cfg.alpha,
        cfg.gamma, cfg.epsilon_start, cfg.epsilon_end, cfg.epsilon_decay_episodes,
        cfg.found_bonus, cfg.step_cost_per_m, cfg.wall_penalty, cfg.learn_blocked,
        cfg.bootstrap_timeout, SplitMix64(cfg.seed))
    return time.perf_counter() - t0, updates, q


def _cold_compile_s() -> float:
    """Compile the kernel from scratch (no cache) on a toy input; seconds."""
    fresh = numba.njit(cache=False)(run_episodes.py_func)
    q = np.zeros((2, 8))
    nxt = np.full((2, 8), -1, dtype=np.int64)
    nxt[0, 0], nxt[1, 4] = 1, 0
    rss = np.zeros((1, 2))
    t0 = time.perf_counter()
    fresh(q, nxt, np.arange(2), rss, rss, np.zeros(2), 1.0, np.ones(8), np.zeros(1, np.int64),
          False, 0, 0, 1, 0.1, 0.9, 1.0, 0.0, 1, 0.0, 0.0, 0.0, False, False,
          np.zeros(1, np.uint64), np.zeros(1, np.int32), np.zeros(1), np.zeros(1, np.bool_),
          np.zeros(2, np.int64))
    return time.perf_counter() - t0


def bench(mission_path: str, algorithm: str, starts: str, runs: int, py_runs: int,
          py_seconds: float) -> dict[str, float]:
    mission = load_mission(mission_path)
    world = SimWorld.build(mission)
    cfg = TrainConfig.from_mission(mission, algorithm=algorithm, starts=starts)
    results = [train(cfg, mission, world=world, chunk_episodes=cfg.episodes)
               for _ in range(runs)]
    walls = [r.wall_s for r in results]
    updates = results[0].updates
    assert all(r.policy.q.tobytes() == results[0].policy.q.tobytes() for r in results)
    jit_wall = statistics.median(walls)
    jit_rate = updates / jit_wall
    # Python: size the budget from a short probe, then time `py_runs` runs of it.
    probe_eps = 20
    t, u, _ = _python_run(world, cfg, probe_eps)
    per_ep = t / probe_eps
    py_eps = max(probe_eps, min(cfg.episodes, int(py_seconds / max(per_ep, 1e-9))))
    py = [_python_run(world, cfg, py_eps) for _ in range(py_runs)]
    py_wall = statistics.median(p[0] for p in py)
    py_updates = py[0][1]
    py_rate = py_updates / py_wall
    short = train(TrainConfig.from_mission(mission, algorithm=algorithm, starts=starts,
                                           episodes=py_eps), mission, world=world)
    same = bool(np.array_equal(short.policy.q, py[0][2].astype(np.float32)))
    print(f"\n{mission.name}, algorithm {algorithm}, starts {starts}")
    print(f"  JIT   : {cfg.episodes} episodes, {updates} Q-updates, wall "
          f"{jit_wall:.3f} s (median of {runs}: {', '.join(f'{w:.3f}' for w in walls)}), "
          f"{jit_rate / 1e6:.1f} M updates/s")
    print(f"  Python: {py_eps} episodes, {py_updates} Q-updates, wall {py_wall:.3f} s "
          f"(median of {py_runs}), {py_rate / 1e6:.3f} M updates/s")
    print(f"  ratio : {jit_rate / py_rate:.0f} x faster per Q-update; "
          f"30000 episodes in Python would take ~{updates / py_rate:.0f} s")
    print(f"  same Q-table after {py_eps} episodes (JIT vs Python, bit for bit): {same}")
    return {"jit_wall_s": jit_wall, "jit_rate": jit_rate, "py_rate": py_rate,
            "ratio": jit_rate / py_rate, "same": float(same)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mission", default="missions/floorplan1.yaml")
    parser.add_argument("--runs", type=int, default=5, help="JIT runs (median)")
    parser.add_argument("--py-runs", type=int, default=3, help="Python runs (median)")
    parser.add_argument("--py-seconds", type=float, default=2.0,
                        help="rough wall budget of one Python run")
    parser.add_argument("--core", type=int, default=None, help="pin to this CPU core")
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        core = args.core if args.core is not None else min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {core})
        print(f"pinned to CPU core {core}; numba {numba.__version__}, numpy {np.__version__}")
    t0 = time.perf_counter()
    world = SimWorld.build(load_mission(args.mission))
    cfg = TrainConfig.from_mission(world.mission, episodes=1)
    train(cfg, world.mission, world=world)  # load the kernel from the on-disk cache
    print(f"JIT: cold compile {_cold_compile_s():.2f} s; cache load + map "
          f"{time.perf_counter() - t0:.2f} s (neither counted below)")
    ok = True
    for algorithm, starts in (("paper", "mission"), ("default", "mission"),
                              ("default", "random")):
        r = bench(args.mission, algorithm, starts, args.runs, args.py_runs, args.py_seconds)
        ok &= r["jit_rate"] >= 10e6 and r["jit_wall_s"] < 5.0 and bool(r["same"])
    print(f"\ntargets (>= 10 M Q-updates/s, 30000 episodes < 5 s, same table): "
          f"{'met' if ok else 'NOT met'}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
