"""The evaluation on a drifting position estimate (companion/evaluation/drift.py) and the drift
rule itself (sar_common/odometry.py)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from companion.evaluation.drift import Drift
from companion.evaluation.truth import TruthWorld, WorldDraw
from companion.evaluation.victims import draw_victims, evaluate_unknown, run_search
from companion.search.factory import make_searcher
from companion.search.plan import KnownPlan
from rf_world.geometry import FloorPlanGeometry
from rf_world.mission import Mission
from sar_common.odometry import OdometryDrift

NOISY = {"sigma_db": 6.0, "fading": "rician", "rician_k_db": 6.0, "noise_db": 2.0}


def test_no_drift_flies_exactly_as_run_search(door: Mission) -> None:
    """Differential: with 0 % drift the drifting flight is `run_search`, search for search."""
    plan = KnownPlan.of(door)
    geometry = FloorPlanGeometry(door.floorplan)
    victims = draw_victims(plan, 4, np.random.default_rng(3))
    for k, v in enumerate(victims):
        truth = TruthWorld(mission=door, victim_xy=v, world_seed=(1, k),
                           draw=WorldDraw(**NOISY), plan=plan)  # type: ignore[arg-type]
        rows = []
        for fly in (run_search, Drift(0.0).run_search):
            rows.append(fly(make_searcher("descent", door, plan=plan), truth, method="descent",
                            victim=k, search_rng=np.random.default_rng((0, k)),
                            world_rng=np.random.default_rng((1, k, 1)), geometry=geometry))
        a, b = (dataclasses.asdict(r) for r in rows)
        for key in ("path_m", "spl", "ratio", "compute_s", "decision_ms_median",
                    "flight_time_s"):
            if key in ("compute_s", "decision_ms_median"):
                a.pop(key), b.pop(key)
            elif a[key] is None:
                assert b[key] is None
            else:
                assert b.pop(key) == pytest.approx(a.pop(key), abs=1e-9), key
        assert a == b


def test_drift_moves_the_truth_away_from_the_cells_believed(door: Mission) -> None:
    plan = KnownPlan.of(door)
    victims = draw_victims(plan, 3, np.random.default_rng(3))
    drifted = evaluate_unknown(door, victims, searchers={
        "descent": lambda: make_searcher("descent", door, plan=plan)}, methods=["descent"],
        seed=0, world_seed=1, draw=WorldDraw(**NOISY), plan=plan,  # type: ignore[arg-type]
        drift=Drift(20.0, seed=1))
    runs = drifted.runs["descent"]
    # At 20 % the true end is visibly off the centre of the last cell believed.
    off = [math.dist(r.end_xy, plan.xy[r.cells[-1]]) for r in runs if r.path_m > 5]
    assert off and max(off) > 0.5
    # The truth judges: a success ends within the found radius of the victim, truly.
    for r in runs:
        if r.success:
            assert math.dist(r.end_xy, r.victim_xy) <= door.search.found_radius_m + 1e-9
        assert r.wall_penetrations == 0


def test_the_drift_grows_with_the_distance_flown_and_is_seeded() -> None:
    def walk(seed: int, metres: int, pct: float = 1.0) -> OdometryDrift:
        odo = OdometryDrift(pct=pct, rng=np.random.default_rng(seed))
        for _ in range(metres):
            odo.moved(1.0, 0.0)
        return odo

    assert walk(0, 100).offset == walk(0, 100).offset
    assert walk(0, 100).offset != walk(1, 100).offset
    final = [math.hypot(*walk(s, 100).offset) for s in range(200)]
    # Never more than pct % of the distance flown; on average a good part of it.
    assert max(final) <= 1.0 + 1e-9
    assert 0.4 < float(np.mean(final)) < 1.0
    assert walk(0, 100, pct=0.0).offset == (0.0, 0.0)
    odo = OdometryDrift(pct=0.0, yaw_deg_per_min=6.0, rng=np.random.default_rng(0))
    odo.elapsed(150.0)  # 15 degrees of yaw error, then 10 m north
    odo.moved(10.0, 0.0)
    assert odo.yaw_error_rad == pytest.approx(math.radians(15.0))
    assert odo.offset == pytest.approx((10 * math.cos(math.radians(15)) - 10,
                                        10 * math.sin(math.radians(15))))
    est = odo.estimate(3.0, 4.0)
    assert odo.truth(*est) == pytest.approx((3.0, 4.0))
    with pytest.raises(ValueError, match="0..100"):
        OdometryDrift(pct=-1.0, rng=np.random.default_rng(0))
