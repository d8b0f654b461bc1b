"""A move a wall stops, flown for real: the autopilot stops the drone short of the wall, the
companion reports `wall_blocked`, goes back to its cell and, as the paper, takes another
action at random (seeded); the cell path equals the one `companion eval` predicts with the
same seed, blocks included, and no wall is crossed or even touched.

The companion judges the block from the motion alone (the drone stands still short of the
setpoint); what the autopilot says about it plays no part."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
from pathlib import Path

import numpy as np
from flight_support import FP2, FlightStack
from testkit import REPO, console_script

from companion.policy import Policy, load_policy, save_policy
from companion.sil import wall_penetrations
from companion.training.trainer import grid_meta
from rf_world.geometry import FloorPlanGeometry
from rf_world.mission import load_mission


def closest_approach_m(mission_path: Path, xy: np.ndarray) -> float:
    """The smallest distance (m) of any ground-truth position to any wall surface."""
    return float(FloorPlanGeometry(load_mission(mission_path).floorplan).clearance_many(xy).min())


def test_wall_block_then_random_action_as_predicted(tmp_path: Path,
                                                    policies: dict[str, Path]) -> None:
    short = tmp_path / "floorplan2-short.yaml"
    short.write_text(FP2.read_text().replace("max_steps: 500", "max_steps: 14"))
    mission = load_mission(short)
    base = load_policy(policies["floorplan2"])
    q = np.zeros_like(base.q)
    q[:, 0] = 1.0  # always north: from the take-off office straight into its north wall
    north = tmp_path / "north.npz"
    save_policy(north, Policy(q=q, meta=dataclasses.replace(
        base.meta, mission_sha256=mission.sha256)))
    ev = tmp_path / "eval.json"
    res = subprocess.run([console_script("companion"), "eval", str(short), "--policy",
                          str(north), "--seed", "0", "--json", str(ev), "--no-baselines"],
                         capture_output=True, text=True, cwd=REPO, timeout=300)
    assert res.returncode == 1, res.stderr  # the search fails: the policy is absurd
    predicted = json.loads(ev.read_text())["per_start"][0]
    assert predicted["wall_blocks"] >= 1
    with FlightStack(tmp_path, mission=short, policy=north, personality="px4",
                     backend="pymavlink", fly_args=("--seed", "0")) as stack:
        code, summary = stack.result(120)
        blocked = stack.wait_event("wall_blocked", 10)
        xy = stack.watcher.xy()
        steps = stack.records("step")
    assert code == 1 and summary["outcome"] == "not_found", stack.fly.text()[-2000:]
    grid = grid_meta(mission)
    flown = [mission.uav.start] + [grid.center_plan(grid.state(iy, ix))
                                   for iy, ix in summary["cells"]]
    assert flown == [tuple(p) for p in predicted["path_xy"]]
    assert summary["wall_blocks"] == predicted["wall_blocks"]
    # The first block: heading north from cell (5, 14) into the wall at y = 15 (0.2 m thick,
    # clearance 0.3 m): stopped about 14.6, never past it.
    assert blocked["action"] == "N"
    x, y = blocked["stopped_at"]
    assert math.isclose(x, 5.0, abs_tol=0.05) and 14.3 < y < 14.65
    first = next(r for r in steps if r["outcome"] == "wall_blocked")
    assert (first["action"], first["stopped_at"]) == ("N", blocked["stopped_at"])
    assert sum(r["outcome"] == "wall_blocked" for r in steps) == summary["wall_blocks"]
    assert len(xy) > 100 and wall_penetrations(mission, xy) == 0
    # Never inside a wall, nor closer to one than the drone's radius (0.3 m): the autopilot
    # stops it at its clearance (a millimetre of numerical slack).
    assert closest_approach_m(short, xy) >= mission.uav.radius_m - 1e-3
