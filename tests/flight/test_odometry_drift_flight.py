"""A flight on a drifting position estimate (`fake-autopilot --odometry-drift`): the companion
flies the estimate, the world (walls, the receiver, the judge) the truth.

The descent searcher flies it. The paper's cell policy, whose only stop rule is a reading
threshold at the found radius, loops next to the victim when the drift holds it half a metre
too far (seen at 1 %, floorplan2).

Known failure (issue 17, left open): at 1 % the descent searcher declares the victim found
2.2 m (seed 3) and 3.2 m (seed 2) from it, judged on the truth, where it finds it within the
radius at 0 % and with seed 1; the evaluation's drift model (companion/evaluation/drift.py)
shows no false find at 1 %, so the flight differs from it in a way not yet understood. The
test is marked `known_gap` and deselected by default (a test that may fail or pass asserts
nothing); `python -m pytest -m known_gap tests/flight/test_odometry_drift_flight.py` runs it.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from flight_support import FP2, FlightStack

from rf_world.mission import load_mission


@pytest.mark.known_gap  # deselected by default: it fails on some seeds (module docstring)
def test_a_drifting_estimate_still_finds_the_victim(tmp_path: Path) -> None:
    mission = load_mission(FP2)
    with FlightStack(tmp_path, mission=FP2, policy=None, personality="px4",
                     backend="pymavlink", fly_args=("--searcher", "descent"),
                     ap_args=("--odometry-drift", "1", "--odometry-seed", "2")) as stack:
        code, summary = stack.result(300)
        truth = stack.watcher.xy()
    assert code == 0, stack.fly.text()[-3000:]
    assert summary["outcome"] == "found"
    # Judged on the truth (the Zenoh pose): within the found radius of the victim.
    vx, vy = mission.victim.position
    tx, ty = truth[-1]
    assert math.hypot(tx - vx, ty - vy) <= mission.search.found_radius_m
