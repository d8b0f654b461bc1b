"""The low-battery return on the real stack: a short battery on fake-autopilot, the companion
flies home along the known moves before it runs out, lands there with its reserve and says so
(`returned_low_battery`, on MQTT and in the flight summary); the autopilot never runs empty in
the air. One flight per way home: the plan's (a searcher, pymavlink x ardupilot) and the moves
flown (a cell policy, which has no plan, through `companion sil`, mavsdk x px4)."""

from __future__ import annotations

import json
import math
import os
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
from flight_support import FP2, FlightStack
from testkit import REPO, console_script

from companion.flight.flyer import plan_mission
from companion.search.plan import KnownPlan
from companion.sil import wall_penetrations
from rf_world.mission import load_mission

HERE = Path(__file__).resolve().parent
FAR = (55.0, 38.0)
"""A target across floorplan2, through its door: far enough for the battery to run short."""


def autopilot_stats(log_text: str) -> dict[str, Any]:
    """The autopilot's closing figures (its last `stopped: {...}` log line)."""
    line = next(ln for ln in reversed(log_text.splitlines()) if "stopped:" in ln)
    return dict(json.loads(line.split("stopped:", 1)[1]))


def test_a_searcher_flies_home_on_the_plan_before_the_battery_runs_out(tmp_path: Path) -> None:
    env = {"PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]),
           "ORACLE_VICTIM": f"{FAR[0]:g},{FAR[1]:g}", "ORACLE_BUMP": "0"}
    with FlightStack(tmp_path, mission=FP2, policy=None, personality="ardupilot",
                     backend="pymavlink", ap_args=("--battery-s", "150"),
                     fly_args=("--searcher", "oracle_searcher:make"), fly_env=env) as stack:
        code, summary = stack.result(180)
        assert stack.fly is not None, "companion fly never started"
        event = stack.wait_event("returned_low_battery", 10)    # on MQTT
        statuses = [b.get("state") for t, b in stack.recorder.messages  # type: ignore[union-attr]
                    if t.endswith("/status") and isinstance(b, dict)]
        xy = stack.watcher.xy()
        stack.ap.stop()  # type: ignore[union-attr]  # its closing figures into its log
        stats = autopilot_stats(stack.ap.text())  # type: ignore[union-attr]
    assert code == 1, stack.fly.text()[-3000:]  # the victim not found: exit 1
    assert summary["outcome"] == "not_found" and summary["reason"].startswith("low battery")
    battery = summary["battery"]
    assert battery["returned_low_battery"] is True
    assert battery["landed_pct"] >= battery["reserve_pct"] == 20.0
    assert battery["home_xy"][-1] == list(load_mission(FP2).uav.start)
    assert "returned_low_battery" in summary["failsafes"] and summary["vehicle_secured"]
    assert event["reserve_pct"] == 20.0 and event["seconds_left_s"] <= event["home_s"]
    assert "returning" in statuses and statuses[-1] == "landed"
    # Home on the plan's shortest path: the event's figure is rf_world's Dijkstra from there.
    plan = KnownPlan.of(plan_mission(FP2))
    home = plan.path_m(np.arange(plan.n_cells) == plan.start_cell)
    assert math.isclose(event["home_path_m"], home[plan.cell_of(*event["xy"])], abs_tol=1e-2)
    assert event["home_path_m"] > 10  # it had gone a long way (through the door)
    # On the ground truth: no wall crossed, landed at the take-off point, battery never empty.
    mission = load_mission(FP2)
    assert len(xy) > 100 and wall_penetrations(mission, xy) == 0
    assert math.dist(xy[-1], mission.uav.start) < 0.3
    assert stats["out_of_battery_in_air"] == 0 and stats["battery_failsafe"] == "none"
    assert stats["battery_pct"] > 0


def test_sil_battery_s_returns_a_cell_policy_home_the_way_it_came(
        tmp_path: Path, policies: dict[str, Path]) -> None:
    out = tmp_path / "runs"
    res = subprocess.run([console_script("companion"), "sil", str(FP2), "--policy",
                          str(policies["floorplan2"]), "--battery-s", "100", "--speed", "20",
                          "--json", str(tmp_path / "sil.json"), "--out", str(out),
                          "--uav", f"bat{os.getpid()}"],
                         capture_output=True, text=True, cwd=REPO, timeout=180)
    assert res.returncode == 1, res.stdout[-3000:] + res.stderr[-3000:]
    figures = json.loads((tmp_path / "sil.json").read_text())
    start = figures["per_start"][0]
    assert start["outcome"] == "not_found" and start["returned_low_battery"] is True
    assert start["battery_landed_pct"] >= 20.0 and start["battery_failsafe"] == "none"
    assert start["landed_from_home_m"] < 0.3
    assert figures["summary"]["out_of_battery"] == 0
    assert figures["summary"]["wall_penetrations"] == 0
    assert "out of battery in the air: 0" in res.stdout
    run_dir = Path(figures["run_dir"])
    records = [json.loads(line) for log in run_dir.glob("*/flight.jsonl")
               for line in log.read_text().splitlines()]
    returned = [r for r in records if r.get("event") == "returned_low_battery"]
    assert len(returned) == 1 and returned[0]["home_path_m"] > 0
    # The way home is the way flown, at most: no longer than the path the search had flown.
    assert returned[0]["home_path_m"] <= start["path_m"] + 0.01  # (rounded to the cm)
