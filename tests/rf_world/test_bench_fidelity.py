"""bench/bench_fidelity.py's statistics: the maps' no-signal cells count as the sensitivity."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rf_support import small_mission
from testkit import load_bench

from rf_world.maps import compute_map


def test_point_map_no_signal_cells_are_floored_at_the_sensitivity() -> None:
    """Regression: a point map stores NaN below the sensitivity, and `agreement` floored with
    `np.maximum`, which keeps a NaN, so every point figure of a plan came out NaN. The figures
    must equal those of the same cells with the NaN set to the sensitivity by hand."""
    bench = load_bench("bench_fidelity")
    room = small_mission()
    # A sensitivity at the median of the direct-path map leaves about half its cells without
    # signal; the order-2 map, stronger, reaches it in some of those and not in others.
    unfloored = compute_map(room).rss_dbm[0]
    floor = float(np.median(unfloored))
    room = room.with_changes(uav={"receiver": {"sensitivity_dbm": floor}})
    ours = compute_map(room).rss_dbm[0].astype(float)
    rss_map = compute_map(room.with_changes(radio={"reflections": 2}))
    ref = rss_map.rss_dbm[0].astype(float)
    free = rss_map.free
    silent_ours, silent_ref = np.isnan(ours), np.isnan(ref)
    assert (free & silent_ours & ~silent_ref).any(), "no cell reached by the reference only"
    assert (free & silent_ours & silent_ref).any(), "no cell reached by neither map"

    got = bench.agreement(ours, ref, free, floor)

    reached = free & ~(silent_ours & silent_ref)
    expected = bench.agreement(np.where(silent_ours, floor, ours),
                               np.where(silent_ref, floor, ref), reached, floor)
    assert all(math.isfinite(v) for v in got.values()), got
    assert got["n"] == expected["n"] == int(reached.sum())
    for key in ("bias_db", "rmse_db", "r", "p90_db"):
        assert got[key] == pytest.approx(expected[key], rel=1e-12, abs=1e-12), key
