"""No signal (docs/DESIGN.md section 4.6): rf-world serve publishes `"rss_dbm": null` below the
receiver's sensitivity, and the companion takes a null reading as a valid sample below any
threshold."""

from __future__ import annotations

import asyncio
import logging
import time
import uuid
from pathlib import Path

import numpy as np
import pytest
import yaml
import zenoh
from flight_support import Proc
from test_rf_serve import Harness, serve_cmd
from test_search_step import LIMITS, tiny_policy
from testkit import REPO, free_port, wait_until_async

from companion.flight.rss import RssInput, mean_dbm
from companion.policy import Observation
from companion.search.cell import SearchProgress, next_decision
from rf_world.mission import load_mission
from rf_world.radio import RadioScene
from sar_common.zenoh import PayloadError, RssSample, rss_key, zenoh_config

LOG = logging.getLogger("test.no_signal")


def test_null_parses_as_no_signal_and_a_missing_field_is_refused() -> None:
    s = RssSample(t=1.0, seq=3, rss_dbm=None, frequency_hz=2.4e9, heading_deg=0.0,
                  antenna="omni")
    assert b'"rss_dbm": null' in s.to_json()
    assert RssSample.from_json(s.to_json()).rss_dbm is None
    with pytest.raises(PayloadError, match="rss_dbm"):
        RssSample.from_json(b'{"t":0,"seq":1,"frequency_hz":1,"heading_deg":0,"antenna":"omni"}')


def test_no_signal_in_the_mean_and_the_search_step() -> None:
    assert mean_dbm([None]) is None
    assert mean_dbm([None, None]) is None
    assert mean_dbm([None, -40.0]) == pytest.approx(-40.0 - 10 * np.log10(2.0))
    d = next_decision(tiny_policy(), Observation(0, 0, None), None, SearchProgress(), LIMITS,
                      np.random.default_rng(0))
    assert d.kind == "move" and d.rss_dbm is None  # below any threshold: search on


async def test_a_null_reading_is_fresh_not_silence() -> None:
    port = free_port()
    key = rss_key(f"t{uuid.uuid4().hex[:6]}")
    sub_session = zenoh.open(zenoh_config(listen=[f"tcp/127.0.0.1:{port}"]))
    pub_session = zenoh.open(zenoh_config(connect=[f"tcp/127.0.0.1:{port}"]))
    rss = RssInput(sub_session, key, loop=asyncio.get_running_loop(), logger=LOG)
    rss.start()
    try:
        pub = pub_session.declare_publisher(key)
        await wait_until_async(lambda: pub.matching_status.matching, 10, "the subscriber to match")
        mark = time.monotonic()
        task = asyncio.create_task(rss.fresh(mark, 2, timeout_s=5))
        for seq in (1, 2):
            pub.put(RssSample(t=seq * 0.05, seq=seq, rss_dbm=None, frequency_hz=2.4e9,
                              heading_deg=0.0, antenna="directional").to_json())
        mean, readings = await task
        assert mean is None and [r.sample.rss_dbm for r in readings] == [None, None]
        assert rss.dropped == 0 and rss.received == 2
    finally:
        rss.close()
        pub_session.close()
        sub_session.close()


def test_serve_publishes_null_below_the_sensitivity(tmp_path: Path) -> None:
    plan = yaml.safe_load((REPO / "missions" / "floorplan2.yaml").read_text(encoding="utf-8"))
    plan["uav"]["receiver"]["sensitivity_dbm"] = -50.0
    mission_path = tmp_path / "deaf.yaml"
    mission_path.write_text(yaml.safe_dump(plan), encoding="utf-8")
    scene = RadioScene(load_mission(mission_path))
    far, near = (5.3, 5.7, 33.0), (38.0, 28.0, 180.0)
    assert float(scene.rss_dbm([[far[0], far[1], 1.5]], [far[2]])[0]) < -50.0
    want_near = float(scene.rss_dbm([[near[0], near[1], 1.5]], [near[2]])[0])
    assert want_near > -50.0
    uav, port = f"t{uuid.uuid4().hex[:6]}", free_port()
    h = Harness(port, uav)
    proc = Proc(serve_cmd(mission_path, uav, port), tmp_path / "serve.log")
    try:
        assert h.alive.wait(60), proc.text()
        assert h.pose(1, *far).rss_dbm is None
        assert h.pose(2, *near).rss_dbm == pytest.approx(want_near, abs=1e-9)
    finally:
        proc.stop()
        h.close()
    assert proc.proc.returncode == 0, proc.text()
