"""`companion sil` with three phones (issue 18): every victim found, each declaration judged on
the truth, real parts throughout (fake-autopilot, `rf-world serve` with three `--victim` over
Zenoh loopback, both MAVLink backends, a Mosquitto broker the test listens to).

missions/floorplan2.yaml with three victims in three rooms (55, 38), (38, 27) (the inner room,
by its door only) and (10, 33), served as frames that collide (`rf_world.frames`: which frames
are decoded is random, seeded, and so is when the drone hears each phone); the descent
searcher (the cheapest belief searcher) inside `MultiSearcher`. A flight must find all three
(each declared within `search.found_radius_m` of the victim it names), with 0 wall
penetrations on the ground truth, one `victim_found` on MQTT per phone (the last `final`), and
exit 0; replayed on the readings the flight log recorded, the searcher decides every move and
declaration the flight made (what was flown is what it decided on what was heard). The same
flights in the noisy world of tests/flight/test_e2e_unknown.py succeed too, but a search of
three phones there fails now and then by the method's own statistics (its bar is found-all
>= 90 %), which a test run on every change must not.

A searcher that declares the first phone it hears at the start makes a false find: exit 1,
counted on that id.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from flight_support import FP2, MqttRecorder, mosquitto, read_flight_log
from testkit import REPO, console_script, wait_until

from companion.flight.flyer import build_searcher
from companion.search.api import Observed
from rf_world.mission import load_mission
from sar_common.actions import ACTION_NAMES

SIL = [console_script("companion"), "sil"]
HERE = Path(__file__).parent
VICTIMS = {"phone-1": (55.0, 38.0), "phone-2": (38.0, 27.0), "phone-3": (10.0, 33.0)}
VICTIM_FLAGS = [f"--victim={x:g},{y:g}" for x, y in VICTIMS.values()]
PAIRS = [pytest.param("mavsdk", "px4", id="mavsdk-px4"),
         pytest.param("pymavlink", "ardupilot", id="pymavlink-ardupilot"),
         pytest.param("mavsdk", "ardupilot", id="mavsdk-ardupilot", marks=pytest.mark.matrix),
         pytest.param("pymavlink", "px4", id="pymavlink-px4", marks=pytest.mark.matrix)]


def replay(mission: Path, records: list[dict[str, object]]) -> int:
    """Every decision of the flight log (`step` records, `victim_found` events) made again by a
    fresh searcher on the readings recorded; the number of decisions checked."""
    flown = build_searcher("descent", mission, policy=None)
    searcher, grid = flown.searcher, flown.grid
    decisions = [r for r in records if r.get("kind") == "step" or
                 (r.get("kind") == "event" and r.get("event") == "victim_found")]
    first = decisions[0]
    searcher.reset(grid.state(*first["cell"]), first["heading_deg"], np.random.default_rng(0))
    for r in decisions:
        obs = Observed(grid.state(*r["cell"]), r["heading_deg"], None, r["blocked_before"],
                       tuple(r["readings"].items()))
        choice = searcher.decide(obs)
        if r["kind"] == "step":
            assert choice.kind == "move" and ACTION_NAMES[choice.action] == r["action"], r
        else:
            assert (choice.kind, choice.tx_id, choice.final) == ("found", r["tx_id"],
                                                                  r["final"]), r
    return len(decisions)


def sil(tmp: Path, mission: Path, *args: str, broker_port: int, uav: str,
        env: dict[str, str] | None = None) -> tuple[subprocess.CompletedProcess[str],
                                                     dict[str, object]]:
    out = tmp / "sil.json"
    res = subprocess.run([*SIL, str(mission), *args, *VICTIM_FLAGS, "--speed", "40",
                          "--uav", uav, "--out", str(tmp / "runs"), "--json", str(out),
                          f"--fly-arg=--mqtt=mqtt://127.0.0.1:{broker_port}"],
                         capture_output=True, text=True, cwd=REPO, timeout=400,
                         env={**os.environ, **(env or {})})
    figures = json.loads(out.read_text()) if out.exists() else {}
    return res, figures


@pytest.mark.parametrize(("backend", "personality"), PAIRS)
def test_sil_finds_all_three_phones(tmp_path: Path, backend: str, personality: str) -> None:
    mission = FP2
    build_searcher("descent", mission, policy=None)  # the plan model cached before the flight
    uav = f"ph{os.getpid()}{backend[:2]}"
    with mosquitto() as broker, MqttRecorder(broker.port, f"sar/{uav}/events") as rec:
        res, figures = sil(tmp_path, mission, "--searcher", "descent", "--backend", backend,
                           "--personality", personality, broker_port=broker.port, uav=uav)
        log = res.stdout[-4000:] + res.stderr[-2000:]
        assert res.returncode == 0, log
        radius = load_mission(mission).search.found_radius_m
        row = figures["per_start"][0]
        assert {v["tx_id"]: v["outcome"] for v in row["victims"]} == \
            dict.fromkeys(VICTIMS, "found"), log
        for v in row["victims"]:
            assert v["distance_m"] <= radius
            assert math.dist(v["declared_xy"], VICTIMS[v["tx_id"]]) <= radius
        summary = figures["summary"]
        assert summary["found_all_rate"] == 1.0 and summary["false_find_rate"] == 0.0
        assert summary["false_finds"] == {}
        assert summary["wall_penetrations"] == 0
        assert summary["tour_ratio"] is not None and summary["tour_ratio"] >= 1.0
        # One victim_found per phone on MQTT, each with its id and radius; the last is final.
        flight_log = next(Path(figures["run_dir"]).glob("*/flight.jsonl"))
        logged = [r for r in read_flight_log(flight_log)
                  if r.get("kind") == "event" and r.get("event") == "victim_found"]
        assert len(logged) == 3, logged
        records = read_flight_log(flight_log)
        assert replay(mission, records) == row["steps"] + 3
        # The search went on after each of the first two; on_found (land) after the last only.
        kinds = [r.get("event") if r.get("kind") == "event" else r.get("kind") for r in records]
        found_at = [i for i, k in enumerate(kinds) if k == "victim_found"]
        assert kinds.index("land") > found_at[-1]
        assert all("step" in kinds[a:b] for a, b in zip(found_at, found_at[1:], strict=False))
        wait_until(lambda: len(rec.events("victim_found")) >= 3, 10, "three victim_found")
    found = rec.events("victim_found")
    assert sorted(e["tx_id"] for e in found) == sorted(VICTIMS)
    assert [e["final"] for e in found] == [False, False, True]
    assert all(e["victim"] == e["tx_id"] and e["radius_m"] == radius for e in found)
    for e in found:
        assert math.dist((e["position"]["x"], e["position"]["y"]), VICTIMS[e["tx_id"]]) <= radius


def test_sil_false_find_of_one_phone_exits_1(tmp_path: Path) -> None:
    uav = f"pf{os.getpid()}"
    env = {"PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")])}
    with mosquitto() as broker:
        res, figures = sil(tmp_path, FP2, "--searcher", "phones_searcher:declare_first_heard",
                           "--backend", "pymavlink", "--personality", "ardupilot",
                           broker_port=broker.port, uav=uav, env=env)
    log = res.stdout[-4000:] + res.stderr[-2000:]
    assert res.returncode == 1, log
    row = figures["per_start"][0]
    outcomes = {v["tx_id"]: v["outcome"] for v in row["victims"]}
    assert sorted(outcomes.values()) == ["false", "missed", "missed"], log
    declared = next(i for i, o in outcomes.items() if o == "false")
    assert figures["summary"]["false_finds"] == {declared: 1}
    assert figures["summary"]["found_all_rate"] == 0.0
    assert row["outcome"] == "false_find" and figures["exit_code"] == 1
