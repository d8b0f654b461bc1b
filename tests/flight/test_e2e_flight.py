"""End to end on floorplan2, per pair: found, no wall crossed, the path `companion eval` predicts.

Every process is real (mosquitto, rf-world serve, fake-autopilot, companion fly) and talks over
loopback: Zenoh, MAVLink over UDP, MQTT. `companion fly` runs with rf_world made unimportable.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from flight_support import FP2, FlightStack

from companion.sil import wall_penetrations
from companion.training.trainer import grid_meta
from rf_world.mission import load_mission

# The two pairs of the issue first; the cross pairs show each backend flies both personalities.
PAIRS = [("mavsdk", "px4"), ("pymavlink", "ardupilot"), ("mavsdk", "ardupilot"),
         ("pymavlink", "px4")]


@pytest.mark.parametrize(("backend", "personality"), PAIRS)
def test_e2e_floorplan2(tmp_path: Path, policies: dict[str, Path],
                        predicted_fp2: dict[str, object], backend: str,
                        personality: str) -> None:
    mission = load_mission(FP2)
    assert mission.radio.shadowing.sigma_db == 0 and mission.radio.fading == "none" \
        and mission.radio.noise_db == 0, "the path comparison needs a noise-free mission"
    with FlightStack(tmp_path, mission=FP2, policy=policies["floorplan2"],
                     personality=personality, backend=backend) as stack:
        code, summary = stack.result(120)
        assert code == 0, stack.fly.text()[-3000:]
        found = stack.wait_event("victim_found", 10)
        xy = stack.watcher.xy()
        telemetry = [b for t, b in list(stack.recorder.messages)
                     if t.endswith("/telemetry") and isinstance(b, dict)]
    assert summary["outcome"] == "found"
    # The flown cell path is the one the evaluation predicts for the same policy.
    predicted = [tuple(p) for p in predicted_fp2["path_xy"]]  # type: ignore[attr-defined]
    grid = grid_meta(mission)
    flown = [mission.uav.start] + [grid.center_plan(grid.state(iy, ix))
                                   for iy, ix in summary["cells"]]
    assert flown == predicted
    # The summary gives the same path in plan metres, from the take-off cell.
    assert summary["path_xy"] == [list(p) for p in predicted]
    assert summary["steps"] == predicted_fp2["steps"]
    assert math.isclose(summary["path_m"], predicted_fp2["path_m"], rel_tol=1e-9)
    # No wall crossed, on the ground truth the autopilot published.
    assert len(xy) > 100
    assert wall_penetrations(mission, xy) == 0
    # The separate MQTT subscriber got victim_found at the right place.
    pos = found["position"]
    end = predicted[-1]
    assert math.hypot(pos["x"] - end[0], pos["y"] - end[1]) <= 0.15
    vx, vy = mission.victim.position
    assert math.hypot(pos["x"] - vx, pos["y"] - vy) <= mission.search.found_radius_m
    assert found["steps"] == predicted_fp2["steps"]
    assert found["rss_dbm"] >= found["threshold_dbm"]
    assert math.isclose(found["path_m"], predicted_fp2["path_m"], abs_tol=1e-3)
    assert found["time_s"] > 0
    # 1 Hz telemetry while flying: position, heading, RSS.
    assert len(telemetry) >= 3
    assert {"x", "y", "z", "heading_deg", "rss_dbm"} <= set(telemetry[-1])
    # Flight log, trajectory PNG and the MAVLink tlog are there and readable.
    assert Path(summary["plot"]).stat().st_size > 10_000
    assert len(Path(summary["flight_log"]).read_text().splitlines()) > summary["steps"]
    from pymavlink import mavutil
    tlog = mavutil.mavlink_connection(summary["tlog"])
    kinds = set()
    companion_types = set()
    setpoint_t: list[float] = []
    land_t = None
    while (m := tlog.recv_match()) is not None:
        kinds.add((m.get_type(), m.get_srcComponent()))
        if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 191:
            companion_types.add(m.type)
        elif m.get_type() == "SET_POSITION_TARGET_LOCAL_NED" and land_t is None:
            setpoint_t.append(m._timestamp)
        elif m.get_type() == "COMMAND_LONG" and m.command == 21 and land_t is None:
            land_t = m._timestamp
    assert ("HEARTBEAT", 1) in kinds and ("LOCAL_POSITION_NED", 1) in kinds
    assert companion_types == {18}, "companion heartbeat must be ONBOARD_CONTROLLER"
    assert ("SET_POSITION_TARGET_LOCAL_NED", 191) in kinds
    if personality == "px4":
        # OFFBOARD needs a stream faster than 2 Hz, from before the switch until the landing.
        gaps = [b - a for a, b in zip(setpoint_t, setpoint_t[1:], strict=False)]
        assert setpoint_t and max(gaps) < 0.5

