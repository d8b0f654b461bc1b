"""Benchmark: the floorplan1 RSS map (all cells, 8 headings) at reflection orders 0, 1, 2.

    .venv/bin/python bench/bench_rf_map.py [--mission missions/floorplan1.yaml] [--repeats 7]

Prints the median wall time of `rf_world.maps.compute_map` per order, serial (the default)
and with numba threads, after a warm-up call (which includes any JIT compilation), and the
latency of one live `rss_dbm` call at an exact pose. Target: order 2 under 2 s.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from rf_world.maps import compute_map
from rf_world.mission import load_mission
from rf_world.radio import RadioScene

REPO = Path(__file__).resolve().parents[1]


def _median_s(fn, repeats: int) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    t0 = time.perf_counter()
    fn()
    warm = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), warm


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mission", type=Path, default=REPO / "missions" / "floorplan1.yaml")
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    base = load_mission(args.mission)
    m0 = compute_map(base.with_changes(radio={"reflections": 0}))
    print(f"mission {base.name}: grid {m0.rss_dbm.shape[2]} x {m0.rss_dbm.shape[1]} cells, "
          f"{m0.rss_dbm.shape[0]} headings, {args.repeats} repeats")
    for parallel in (False, True):
        label = "numba threads" if parallel else "serial"
        for order in (0, 1, 2):
            mission = base.with_changes(radio={"reflections": order})
            med, warm = _median_s(lambda m=mission, p=parallel: compute_map(m, parallel=p),
                                  args.repeats)
            print(f"order {order} ({label:13s}): median {med:7.3f} s   (warm-up {warm:.2f} s)")
    scene = RadioScene(base)
    pose = np.array([[25.3, 47.9, base.uav.altitude_m]])
    med, _ = _median_s(lambda: scene.rss_dbm(pose, 37.0, rng=np.random.default_rng(0)), 200)
    print(f"live rss_dbm at one exact pose (order {base.radio.reflections}): "
          f"median {med * 1e3:.3f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
