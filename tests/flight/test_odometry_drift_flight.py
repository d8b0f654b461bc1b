"""A flight on a drifting position estimate (`fake-autopilot --odometry-drift`): the companion
flies the estimate, the world (walls, the receiver, the judge) the truth; the search holds.

The descent searcher flies it (its belief tolerates a reading taken off the cell centre); the
paper's cell policy, whose only stop rule is a reading threshold at the found radius, loops
next to the victim when the drift holds it half a metre too far (seen at 1 %, floorplan2).
"""

from __future__ import annotations

import math
from pathlib import Path

from flight_support import FP2, FlightStack

from rf_world.mission import load_mission


def test_a_drifting_estimate_still_finds_the_victim(tmp_path: Path) -> None:
    mission = load_mission(FP2)
    with FlightStack(tmp_path, mission=FP2, policy=None, personality="px4",
                     backend="pymavlink", fly_args=("--searcher", "descent"),
                     ap_args=("--odometry-drift", "2", "--odometry-seed", "2")) as stack:
        code, summary = stack.result(300)
        truth = stack.watcher.xy()
    assert code == 0, stack.fly.text()[-3000:]
    assert summary["outcome"] == "found"
    vx, vy = mission.victim.position
    tx, ty = truth[-1]
    # Judged on the truth (the Zenoh pose): within the found radius of the victim ...
    assert math.hypot(tx - vx, ty - vy) <= mission.search.found_radius_m
    # ... while the estimate the companion flew by ended elsewhere: the drift was there.
    ex, ey = summary["estimate_xy"]
    assert math.hypot(tx - ex, ty - ey) > 0.1
