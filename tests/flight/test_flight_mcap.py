"""`flight.mcap`, the flight record Foxglove plays back, read back with the mcap reader: every
channel present, times in order, and as many messages as the flight log has records."""

from __future__ import annotations

import json
import os
import re
from collections import Counter
from pathlib import Path

import yaml
from flight_support import FP2, FlightStack, read_flight_log
from mcap.reader import make_reader

from companion.flight.belief_grid import decode_belief
from companion.flight.mcap_log import CHANNELS, channel_of

HERE = Path(__file__).resolve().parent
TARGET = (9.0, 7.0)
"""A few steps from floorplan2's take-off point (5, 5), inside the start office."""


def test_flight_mcap_matches_the_flight_log(tmp_path: Path) -> None:
    data = yaml.safe_load(FP2.read_text())
    del data["victim"]["position"]
    mission = tmp_path / "floorplan2-unknown.yaml"
    mission.write_text(yaml.safe_dump(data, sort_keys=False))
    env = {"PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]),
           "ORACLE_VICTIM": f"{TARGET[0]:g},{TARGET[1]:g}"}
    with FlightStack(tmp_path, mission=mission, policy=None, personality="px4",
                     backend="mavsdk", rf_args=("--victim", "38,27"),
                     fly_args=("--searcher", "oracle_searcher:make_with_belief"),
                     fly_env=env) as stack:
        code, summary = stack.result(180)
        assert stack.fly is not None and code == 0, stack.fly.text()[-3000:]
        assert stack.recorder is not None
        mqtt_beliefs = [b for t, b in stack.recorder.messages if t.endswith("/belief")]
        console = stack.fly.text()
    # At INFO, companion fly prints a progress line per step (the bar); its summary
    # names the MCAP file.
    progress = re.findall(r"step (\d+) at \(([-\d.]+), ([-\d.]+)\) m", console)
    assert [int(n) for n, _, _ in progress] == list(range(1, summary["steps"] + 1))
    # Each line of a searcher that shows a posterior gives its mass near the drone (within
    # search.found_radius_m, 2 m here), a probability.
    near = [float(m) for m in re.findall(r"belief within 2 m ([\d.]+)", console)]
    assert len(near) == summary["steps"] and all(0.0 <= m <= 1.0 for m in near)
    assert f"flight_mcap: {summary['flight_mcap']}" in console
    log_path = Path(summary["flight_log"])
    mcap_path = log_path.with_suffix(".mcap")
    assert summary["flight_mcap"] == str(mcap_path)
    lines = read_flight_log(log_path)
    with open(mcap_path, "rb") as fh:
        reader = make_reader(fh)
        summary_section = reader.get_summary()
        assert summary_section is not None
        schemas = {c.topic: summary_section.schemas[c.schema_id]
                   for c in summary_section.channels.values()}
        messages = [(channel.topic, message.log_time, json.loads(message.data))
                    for _schema, channel, message in reader.iter_messages(log_time_order=False)]
    # Every channel, each with its JSON schema.
    assert set(schemas) == set(CHANNELS)
    for topic, schema in schemas.items():
        assert schema.encoding == "jsonschema" and schema.name == CHANNELS[topic][0]
        assert json.loads(schema.data)["type"] == "object"
    # Written in the order of time (on the monotonic clock), within each channel and overall.
    times = [t for _, t, _ in messages]
    assert times == sorted(times)
    # One message per flight-log line on the line's channel; a step also gives a reading and,
    # when a move was flown, a setpoint.
    counts = Counter(topic for topic, _, _ in messages)
    expected = Counter(channel_of(line["kind"]) for line in lines)
    for topic in ("/decision", "/status", "/events", "/flight_log"):
        assert counts[topic] == expected[topic], topic
    steps = [line for line in lines if line["kind"] == "step"]
    assert counts["/reading"] == len(steps) == summary["steps"]
    assert counts["/setpoint"] == sum("target_ned" in s for s in steps)
    assert [m["kind"] for topic, _, m in messages if topic in ("/decision", "/status",
            "/events", "/flight_log")] == [line["kind"] for line in lines]
    # The belief: at most one snapshot per second of flight (and the final one), the same
    # ones MQTT carried.
    beliefs = [m for topic, _, m in messages if topic == "/belief_grid"]
    assert 1 <= len(beliefs) <= summary["flight_wall_s"] + 2
    assert counts["/belief"] == len(beliefs)
    assert len(mqtt_beliefs) >= 1
    last = decode_belief(beliefs[-1])
    assert beliefs[-1]["target"] == list(TARGET)
    ny, nx = beliefs[-1]["shape"]
    iy, ix = divmod(int(last.argmax()), nx)
    ox, oy = beliefs[-1]["origin"]
    assert (ox + ix * beliefs[-1]["spacing_m"], oy + iy * beliefs[-1]["spacing_m"]) == TARGET
    # The pose at every tick of the telemetry loop, the MAVLink state at every fifth (5 Hz and
    # 1 Hz; counted in ticks, which a loaded machine stretches but does not reorder).
    assert counts["/mavlink"] >= 2
    assert counts["/pose"] >= 5 * (counts["/mavlink"] - 1) - 5
    armed = [m["armed"] for topic, _, m in messages if topic == "/mavlink"]
    assert True in armed
