"""Each failsafe exercised for real, on a live stack: RSS stream, autopilot link, broker, operator.

Flights run floorplan2 at --speed 20; the tests act on the processes (stop, restart) at a given
step, seen on MQTT, and wait on MQTT events, flight-log records and exit codes; they check
counters in the flight summary. Never on fixed sleeps, never on the wording of a log line.
"""

from __future__ import annotations

import asyncio
import math
from pathlib import Path

import aiomqtt
from flight_support import FP2, FlightStack
from testkit import wait_until

from rf_world.mission import load_mission


def publish(port: int, topic: str, *payloads: bytes) -> None:
    async def go() -> None:
        async with aiomqtt.Client("127.0.0.1", port) as c:
            for p in payloads:
                await c.publish(topic, p, qos=1)
    asyncio.run(go())


def states(stack: FlightStack) -> list[str]:
    assert stack.recorder is not None
    return [b["state"] for t, b in list(stack.recorder.messages)
            if t.endswith("/status") and isinstance(b, dict)]


def failsafe_reasons(stack: FlightStack) -> list[str]:
    """The failsafe events of the flight log, in order."""
    return [r["reason"] for r in stack.records("event", event="failsafe")]


def test_rss_silent_holds_then_resumes(tmp_path: Path, policies: dict[str, Path]) -> None:
    with FlightStack(tmp_path, mission=FP2, policy=policies["floorplan2"], personality="px4",
                     backend="mavsdk", fly_args=("--rss-timeout-s", "1",
                                                 "--rss-land-s", "60")) as stack:
        stack.wait_steps(8)
        assert stack.rf is not None
        stack.rf.stop()
        hold = stack.wait_event("failsafe", 20, reason="rss_silent")
        assert hold["action"] == "hold"
        steps_at_hold = stack.steps_reported()
        stack.start_rf()
        stack.wait_event("failsafe", 60, reason="rss_restored")
        code, summary = stack.result(120)
    assert code == 0, stack.fly.text()[-2000:]
    assert summary["outcome"] == "found" and summary["failsafes"] == ["rss_silent"]
    assert steps_at_hold >= 8
    assert "failsafe" in states(stack)


def test_rss_lost_lands(tmp_path: Path, policies: dict[str, Path]) -> None:
    with FlightStack(tmp_path, mission=FP2, policy=policies["floorplan2"],
                     personality="ardupilot", backend="pymavlink",
                     fly_args=("--rss-timeout-s", "0.5", "--rss-land-s", "1.5")) as stack:
        stack.wait_steps(5)
        assert stack.rf is not None
        stack.rf.stop()
        stack.wait_event("failsafe", 20, reason="rss_lost", action="land")
        code, summary = stack.result(60)
    assert code == 1
    assert summary["outcome"] == "failed" and summary["reason"] == "RSS lost"
    assert states(stack)[-1] == "landed"
    # Held first, then landed: never restored in between.
    assert failsafe_reasons(stack) == ["rss_silent", "rss_lost"]
    assert summary["failsafes"] == ["rss_silent"]


def test_autopilot_restart_resumes(tmp_path: Path, policies: dict[str, Path]) -> None:
    """Stop the autopilot mid-flight and start it again: setpoints stop, the companion takes
    off again from where the restarted vehicle is (the take-off point) and finds the victim."""
    with FlightStack(tmp_path, mission=FP2, policy=policies["floorplan2"], personality="px4",
                     backend="mavsdk") as stack:
        stack.wait_steps(10)
        assert stack.ap is not None
        stack.ap.stop()
        lost = stack.wait_event("failsafe", 20, reason="link_lost")
        assert lost["action"] == "stop_setpoints"
        stack.start_ap()
        back = stack.wait_event("failsafe", 60, reason="link_restored")
        assert back["action"] == "resume" and back["restarted"] is True
        assert back["setpoints_held"] > 0  # MAVSDK kept streaming: nothing left the socket
        code, summary = stack.result(120)
    assert code == 0, stack.fly.text()[-2000:]
    assert summary["outcome"] == "found" and "link_lost" in summary["failsafes"]
    assert summary["steps"] >= 10 + 52 - 1
    assert failsafe_reasons(stack) == ["link_lost", "link_restored"]
    # Taken off again: the restarted vehicle went back to position control.
    assert len(stack.records("position_control")) == 2


def test_broker_outage_and_malformed_rss_lose_nothing(tmp_path: Path,
                                                      policies: dict[str, Path]) -> None:
    """Stop Mosquitto, make events while it is down (an RSS outage), start it again: the
    separate subscriber gets every event, in order; garbage on the RSS key is dropped."""
    import zenoh

    from sar_common.zenoh import rss_key, zenoh_config

    with FlightStack(tmp_path, mission=FP2, policy=policies["floorplan2"],
                     personality="ardupilot", backend="pymavlink",
                     fly_args=("--rss-timeout-s", "0.5", "--rss-land-s", "60")) as stack:
        injector = zenoh.open(zenoh_config(connect=[f"tcp/127.0.0.1:{stack.z_fly}"]))
        try:
            pub = injector.declare_publisher(rss_key(stack.uav))
            wait_until(lambda: pub.matching_status.matching, 20, "the companion's subscriber")
            stack.wait_steps(5)
            for junk in (b"{oops", b"[]", b'{"t": 1, "seq": 2, "rss_dbm": NaN}', b"\xff" * 9):
                pub.put(junk)
            wait_until(lambda: sum(r["count"] for r in stack.records("rss_dropped")) == 4, 20,
                       "the 4 drops in the flight log")
        finally:
            injector.close()
        stack.broker.stop()  # returns once its port is closed
        assert stack.rf is not None
        stack.rf.stop()
        # Made while the broker is down: only the flight log has them for now.
        stack.wait_records("event", 1, 20, event="failsafe", reason="rss_silent")
        stack.start_rf()
        stack.wait_records("event", 1, 60, event="failsafe", reason="rss_restored")
        assert not stack.recorder.events("failsafe")
        stack.broker.start()
        code, summary = stack.result(120)
        stack.wait_event("victim_found", 30)
    assert code == 0, stack.fly.text()[-2000:]
    assert summary["events_undelivered"] == 0 and summary["rss_dropped"] == 4
    got = stack.recorder.events()
    ids = sorted({e["id"] for e in got})
    assert ids == list(range(1, ids[-1] + 1)), f"an event is missing: {ids}"
    kinds = [e["event"] for e in sorted({e["id"]: e for e in got}.values(),
                                        key=lambda e: e["id"])]
    assert kinds[:2] == ["failsafe", "failsafe"] and kinds[-1] == "victim_found"
    assert stack.fly.proc.returncode == 0


def test_operator_abort_after_garbage(tmp_path: Path, policies: dict[str, Path]) -> None:
    with FlightStack(tmp_path, mission=FP2, policy=policies["floorplan2"], personality="px4",
                     backend="pymavlink") as stack:
        stack.wait_steps(4)
        topic = f"sar/{stack.uav}/cmd"
        publish(stack.broker.port, topic, b"", b"\x00\xff garbage", b"take off again",
                b'{"cmd": "selfdestruct"}', b"{not json")
        at = stack.steps_reported()
        stack.wait_steps(at + 2)  # still flying the search
        assert not stack.recorder.events("operator")
        # The broker delivers in order: the abort reaches the companion after the garbage.
        publish(stack.broker.port, topic, b"abort")
        op = stack.wait_event("operator", 20)
        code, summary = stack.result(60)
    assert op["command"] == "abort"
    assert code == 1 and summary["outcome"] == "aborted"
    assert summary["commands_dropped"] == 5
    assert states(stack)[-1] == "landed"


def test_operator_rtl_returns_home(tmp_path: Path, policies: dict[str, Path]) -> None:
    mission = load_mission(FP2)
    with FlightStack(tmp_path, mission=FP2, policy=policies["floorplan2"],
                     personality="ardupilot", backend="mavsdk") as stack:
        stack.wait_steps(6)
        publish(stack.broker.port, f"sar/{stack.uav}/cmd", b'{"cmd": "rtl"}')
        code, summary = stack.result(60)
        xy = stack.watcher.xy()
    assert code == 1 and summary["reason"] == "operator rtl"
    assert "returning" in states(stack) and states(stack)[-1] == "landed"
    x0, y0 = mission.uav.start
    assert math.hypot(xy[-1][0] - x0, xy[-1][1] - y0) < 0.5


def test_sigterm_mid_flight_lands_first(tmp_path: Path, policies: dict[str, Path]) -> None:
    import os
    import signal

    with FlightStack(tmp_path, mission=FP2, policy=policies["floorplan2"], personality="px4",
                     backend="mavsdk") as stack:
        stack.wait_steps(4)
        assert stack.fly is not None
        os.kill(stack.fly.proc.pid, signal.SIGTERM)
        code, summary = stack.result(30)
    assert code == 1 and summary["outcome"] == "aborted"
    assert states(stack)[-1] == "landed"
    # The signal became an operator abort: land first, then exit.
    assert [e["command"] for e in stack.recorder.events("operator")] == ["abort"]


def test_hover_after_found_until_the_operator_says_rtl(tmp_path: Path,
                                                       policies: dict[str, Path]) -> None:
    with FlightStack(tmp_path, mission=FP2, policy=policies["floorplan2"],
                     personality="ardupilot", backend="pymavlink",
                     fly_args=("--on-found", "hover", "--hover-s", "60")) as stack:
        stack.wait_event("victim_found", 60)
        (hover,) = stack.wait_records("hover", 1, 10)
        assert hover["hover_s"] == 60
        publish(stack.broker.port, f"sar/{stack.uav}/cmd", b"rtl")
        code, summary = stack.result(60)
    assert code == 0 and summary["outcome"] == "found"
    seen = states(stack)
    assert seen.index("found") < seen.index("returning") < seen.index("landed")
    assert not stack.records("land")  # returned home, not landed where it hovered
    # The command that ended the hover is an event, so the ground sees it obeyed.
    assert [(e["command"], e["during"]) for e in stack.recorder.events("operator")] == \
        [("rtl", "hover")]


def test_autopilot_back_too_late_lands(tmp_path: Path, policies: dict[str, Path]) -> None:
    """The link back after --link-resume-s: the search is given up, land when it is back."""
    with FlightStack(tmp_path, mission=FP2, policy=policies["floorplan2"],
                     personality="ardupilot", backend="pymavlink",
                     fly_args=("--link-resume-s", "1")) as stack:
        stack.wait_steps(5)
        assert stack.ap is not None
        stack.ap.stop()
        stack.wait_event("failsafe", 20, reason="link_not_restored", action="land_when_back")
        stack.start_ap()
        code, summary = stack.result(60)
    assert code == 1 and summary["reason"] == "autopilot link lost"
    assert states(stack)[-1] == "landed"
