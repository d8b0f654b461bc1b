"""The searcher loop on the real stack, with the victim unknown to the flight.

mosquitto, `rf-world serve --victim`, fake-autopilot and `companion fly --searcher`, each a
process of its own on loopback (Zenoh, MAVLink over UDP, MQTT), on a mission file without
`victim.position`. The searcher flown is `oracle_searcher` (tests/flight): told where the victim
is, it follows a shortest path on the plan, bumps into one wall on purpose and declares found,
so what it decided can be compared with what was flown. It tests the loop, not a search.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from flight_support import FP2, FlightStack
from testkit import REPO, console_script

from companion.flight.flyer import plan_mission, policy_victims
from companion.search.plan import KnownPlan
from companion.sil import wall_penetrations
from companion.sil.summary import judge
from companion.sil.watch import step_line
from rf_world.mission import load_mission
from sar_common.actions import ACTION_NAMES, HEADINGS_DEG

HERE = Path(__file__).resolve().parent
VICTIM = (55.0, 38.0)
"""Where no training mission had a victim (floorplan2's is at (38, 27))."""
PAIRS = [("mavsdk", "px4"), ("pymavlink", "ardupilot")]


def no_victim_mission(tmp: Path) -> Path:
    """floorplan2 without `victim.position`: the flight mission of a victim nobody knows."""
    data = yaml.safe_load(FP2.read_text())
    del data["victim"]["position"]
    out = tmp / "floorplan2-unknown.yaml"
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return out


def oracle_env(target: tuple[float, float], log: Path | None = None,
               bump: bool = False) -> dict[str, str]:
    env = {"PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]),
           "ORACLE_VICTIM": f"{target[0]:g},{target[1]:g}", "ORACLE_BUMP": "1" if bump else "0"}
    if log is not None:
        env["ORACLE_LOG"] = str(log)
    return env


@pytest.mark.parametrize(("backend", "personality"), PAIRS)
def test_searcher_flies_what_it_decides(tmp_path: Path, backend: str, personality: str) -> None:
    from oracle_searcher import planned_path

    mission_path = no_victim_mission(tmp_path)
    log = tmp_path / "oracle.jsonl"
    with FlightStack(tmp_path, mission=mission_path, policy=None, personality=personality,
                     backend=backend, rf_args=("--victim", "55,38"),
                     fly_args=("--searcher", "oracle_searcher:make"),
                     fly_env=oracle_env(VICTIM, log, bump=True)) as stack:
        code, summary = stack.result(180)
        assert stack.fly is not None and code == 0, stack.fly and stack.fly.text()[-3000:]
        found = stack.wait_event("victim_found", 10)
        xy = stack.watcher.xy()
        steps = stack.records("step")
    plan = KnownPlan.of(plan_mission(mission_path))
    path = planned_path(plan, plan.start_cell, plan.cell_of(*VICTIM))
    records = [json.loads(line) for line in log.read_text().splitlines()]
    reset, decisions = records[0], records[1:]
    assert reset["reset"] == plan.start_cell
    assert [tuple(p) for p in reset["path"]] == path
    # The flown path (plan metres) is the searcher's: start, then every cell it moved to.
    decided = [plan.xy[plan.start_cell]] + [plan.xy[plan.next_state[c, a]] for c, a in path]
    assert np.allclose(summary["path_xy"], decided, atol=1e-9)
    assert summary["steps"] == len(path)
    assert [tuple(c) for c in summary["cells"]] == \
        [plan.grid.cell(int(plan.next_state[c, a])) for c, a in path]
    # One move refused by a wall, reported blocked at the same cell with that move's heading.
    moves = [d for d in decisions if d["choice"]["kind"] == "move"]
    assert len(moves) == len(path) + 1
    bump = next(i for i, d in enumerate(decisions)
                if d["choice"]["reason"] == "into a wall, on purpose")
    after = decisions[bump + 1]["obs"]
    assert after["blocked"] is True and after["cell"] == decisions[bump]["obs"]["cell"]
    assert after["heading_deg"] == HEADINGS_DEG[decisions[bump]["choice"]["action"]]
    assert sum(d["obs"]["blocked"] for d in decisions) == 1
    assert summary["wall_blocks"] == 1
    assert [s["outcome"] for s in steps].count("wall_blocked") == 1
    assert decisions[-1]["choice"]["kind"] == "found"
    assert decisions[-1]["obs"]["cell"] == plan.cell_of(*VICTIM)
    # The flight log's steps are the decided moves, at plan (x, y) metres, each one timed.
    assert [s["action"] for s in steps] == [ACTION_NAMES[m["choice"]["action"]] for m in moves]
    assert [s["xy"] for s in steps] == [list(plan.xy[m["obs"]["cell"]]) for m in moves]
    assert all(s["decide_ms"] >= 0 for s in steps)
    assert summary["decide_ms"]["n"] == len(decisions) and summary["searcher"] == "oracle"
    # Found where the victim is, no wall crossed on the ground truth.
    radius = load_mission(mission_path).search.found_radius_m
    assert summary["outcome"] == "found"
    assert math.dist(summary["estimate_xy"], VICTIM) <= radius
    assert math.dist((found["position"]["x"], found["position"]["y"]), VICTIM) <= radius
    assert found["searcher"] == "oracle" and found["steps"] == len(path)
    assert len(xy) > 100
    assert wall_penetrations(load_mission(mission_path), xy) == 0


@pytest.mark.parametrize(("victim", "needle"), [
    ("abc", "--victim: expected X,Y"),
    ("1,2,3", "--victim: expected X,Y"),
    ("70,10", "--victim 70,10: outside the plan"),
    ("nan,3", "outside the plan"),
    ("30,25", "--victim 30,25: inside a wall"),
])
def test_serve_refuses_a_bad_victim(victim: str, needle: str) -> None:
    out = subprocess.run([console_script("rf-world"), "serve", str(FP2), "--victim", victim],
                         capture_output=True, text=True, cwd=REPO, timeout=60)
    assert out.returncode == 2, out.stdout + out.stderr
    assert needle in out.stdout and "Traceback" not in out.stdout + out.stderr


def test_serve_needs_a_victim_somewhere(tmp_path: Path) -> None:
    out = subprocess.run([console_script("rf-world"), "serve", str(no_victim_mission(tmp_path))],
                         capture_output=True, text=True, cwd=REPO, timeout=60)
    assert out.returncode == 2
    assert "pass --victim X,Y" in out.stdout and "Traceback" not in out.stdout + out.stderr


@pytest.mark.parametrize(("args", "needle"), [
    (("--searcher", "greedy"), "--searcher: needs --mission"),
    (("--searcher", "nonesuch", "--mission", "{mission}"), "unknown searcher 'nonesuch'"),
    (("--searcher", "nomodule_xyz:make", "--mission", "{mission}"), "cannot import it"),
    (("--mission", "{mission}"), "give --policy q.npz or --searcher KIND"),
])
def test_fly_searcher_bad_input_is_exit_2(tmp_path: Path, args: tuple[str, ...],
                                          needle: str) -> None:
    mission = str(no_victim_mission(tmp_path))
    out = subprocess.run([console_script("companion"), "fly",
                          *[a.format(mission=mission) for a in args]],
                         capture_output=True, text=True, cwd=REPO, timeout=60)
    assert out.returncode == 2, out.stderr
    assert needle in out.stderr and "Traceback" not in out.stderr


def test_sil_false_find_exits_1(tmp_path: Path) -> None:
    """The searcher declares found 30 m from the true victim: judged on the truth, exit 1."""
    mission = no_victim_mission(tmp_path)
    declared = (10.0, 10.0)
    res = subprocess.run(
        [console_script("companion"), "sil", str(mission), "--victim", "55,38",
         "--searcher", "oracle_searcher:make", "--speed", "20", "--no-mqtt",
         "--out", str(tmp_path / "runs"), "--json", str(tmp_path / "sil.json"),
         "--uav", f"ff{os.getpid()}"],
        capture_output=True, text=True, cwd=REPO, timeout=240,
        env={**os.environ, **oracle_env(declared)})
    assert res.returncode == 1, res.stdout[-3000:] + res.stderr[-3000:]
    figures = json.loads((tmp_path / "sil.json").read_text())
    start = figures["per_start"][0]
    distance = math.dist(start["estimate_xy"], VICTIM)
    assert start["outcome"] == "false_find" and start["false_find"] is True
    assert start["estimate_error_m"] == pytest.approx(distance) and distance > 30
    assert start["victim_xy"] == list(VICTIM) and start["wall_penetrations"] == 0
    assert figures["summary"]["success_rate"] == 0.0
    assert figures["summary"]["false_find_rate"] == 1.0
    assert re.search(rf"false_find: declared {distance:.2f} m from the victim", res.stdout)


# -- the pure parts -------------------------------------------------------------------------------

def test_judge_on_the_truth() -> None:
    found: dict[str, Any] = {"outcome": "found", "estimate_xy": [54.0, 37.0]}
    assert judge(found, VICTIM, 2.0).outcome == "found"
    assert judge(found, VICTIM, 2.0).error_m == pytest.approx(math.sqrt(2))
    far = {"outcome": "found", "estimate_xy": [45.0, 38.0]}
    assert judge(far, VICTIM, 2.0).outcome == "false_find"
    assert not judge(far, VICTIM, 2.0).success
    assert judge({"outcome": "not_found"}, VICTIM, 2.0).outcome == "not_found"


def test_progress_lines_are_in_metres() -> None:
    rec = {"step": 12, "cell": [24, 13], "xy": [13.0, 24.0], "action": "N", "rss_dbm": -61.234,
           "outcome": "arrived"}
    line = step_line(rec)
    assert "at ( 13.0,  24.0) m" in line and "cell" not in line and "-61.23 dBm" in line
    assert "no signal" in step_line({**rec, "rss_dbm": None})


def test_policy_victims_reads_the_meta(tmp_path: Path) -> None:
    def npz(meta: dict[str, Any]) -> Path:
        path = tmp_path / f"p{len(list(tmp_path.iterdir()))}.npz"
        np.savez(path, q=np.zeros((2, 8), np.float32), meta=np.array(json.dumps(meta)))
        return path

    assert policy_victims(npz({"victims": "random"})) == "random"
    assert policy_victims(npz({"extra": {"victims": "random"}})) == "random"
    assert policy_victims(npz({"encoder": "cell"})) == "mission"
    bad = tmp_path / "bad.npz"
    bad.write_text("not a zip")
    assert policy_victims(bad) == "mission"


@pytest.mark.parametrize(("args", "needle"), [
    (("--victim", "30,25", "--searcher", "greedy"), "--victim 30,25: inside a wall"),
    ((), "pass --victim X,Y"),
])
def test_sil_bad_victim_input_is_exit_2(tmp_path: Path, args: tuple[str, ...],
                                        needle: str) -> None:
    out = subprocess.run([console_script("companion"), "sil", str(no_victim_mission(tmp_path)),
                          *args, "--out", str(tmp_path / "runs")],
                         capture_output=True, text=True, cwd=REPO, timeout=60)
    assert out.returncode == 2, out.stdout + out.stderr
    assert needle in out.stderr and "Traceback" not in out.stderr
    assert not (tmp_path / "runs").exists()


def test_searcher_resumes_after_an_autopilot_restart(tmp_path: Path) -> None:
    """The supervisor interrupts the searcher loop (link lost) and resumes it (link back, the
    restarted vehicle at the take-off point): the searcher is not reset, it is told where the
    drone now is, and the flight ends found."""
    mission_path = no_victim_mission(tmp_path)
    log = tmp_path / "oracle.jsonl"
    with FlightStack(tmp_path, mission=mission_path, policy=None, personality="px4",
                     backend="mavsdk", rf_args=("--victim", "55,38"),
                     fly_args=("--searcher", "oracle_searcher:make"),
                     fly_env=oracle_env(VICTIM, log)) as stack:
        stack.wait_steps(10)
        assert stack.ap is not None
        stack.ap.stop()
        stack.wait_event("failsafe", 20, reason="link_lost")
        stack.start_ap()
        back = stack.wait_event("failsafe", 60, reason="link_restored")
        code, summary = stack.result(180)
    assert back["restarted"] is True
    assert stack.fly is not None
    assert code == 0, stack.fly.text()[-3000:]
    records = [json.loads(line) for line in log.read_text().splitlines()]
    plan = KnownPlan.of(plan_mission(mission_path))
    assert sum("reset" in r for r in records) == 1
    replans = [r["replan"] for r in records if "replan" in r]
    assert replans == [plan.start_cell]
    assert summary["outcome"] == "found" and "link_lost" in summary["failsafes"]
    assert math.dist(summary["estimate_xy"], VICTIM) <= 2.0
    # The path in metres shows the jump back to the take-off point.
    start = list(plan.xy[plan.start_cell])
    assert summary["path_xy"][0] == start and summary["path_xy"].count(start) == 2


def test_the_flights_plan_of_several_victims_has_no_position(tmp_path: Path) -> None:
    """Every victim's position is dropped before the flight's mission is parsed, and the plan
    model's key is that of the first phone's radio, without its position."""
    from companion.search.model import plan_model_key

    data = yaml.safe_load(FP2.read_text())
    one = data.pop("victim")
    data["victims"] = [{**one, "id": "phone-a"}, {**one, "id": "phone-b", "position": [10, 30]}]
    path = tmp_path / "two.yaml"
    path.write_text(yaml.safe_dump(data))
    plan = plan_mission(path)
    assert [v.position for v in plan.victims] == [None, None]
    assert [v.id for v in plan.victims] == ["phone-a", "phone-b"]
    assert len(plan_model_key(plan)) == 20
