"""Each reading carries the vehicle's heading and clock: from the pose key here (MAVLink's
ATTITUDE in tests/flight/test_fly_rf_receiver.py); none before the first heading."""

from __future__ import annotations

import threading
import time
import uuid
from pathlib import Path

import pytest
from radiotap_captures import PHONES, Frame, write_capture
from rx_support import RssRecorder
from test_replay import replay
from testkit import free_port

from rf_receiver.heading import VehicleHeading
from sar_common.zenoh import Pose, pose_key

pytestmark = pytest.mark.timeout(120)


def test_readings_take_the_heading_and_clock_of_the_pose_key(tmp_path: Path) -> None:
    frames = [Frame(i * 0.1, PHONES[0], -50 - i % 4) for i in range(31)]   # 3 s
    capture = write_capture(tmp_path / "c.pcap", frames)
    port, uav = free_port(), f"rx{uuid.uuid4().hex[:6]}"
    stop = threading.Event()
    with RssRecorder(port, uav) as rec:
        pub = rec.session.declare_publisher(pose_key(uav))
        t0 = time.monotonic()

        def poses() -> None:
            seq = 0
            while not stop.wait(0.05):
                seq += 1
                pub.put(Pose(t=500.0 + (time.monotonic() - t0), seq=seq, x=1.0, y=2.0, z=1.5,
                             heading_deg=123.0 + 360.0).to_json())

        thread = threading.Thread(target=poses, daemon=True)
        thread.start()
        try:
            out = replay(capture, port, uav, "--realtime", "--window-s", "0.5",
                         "--attitude-from", "zenoh")
            assert out.returncode == 0, out.stdout + out.stderr
            samples = rec.wait_for(1, 30)
        finally:
            stop.set()
            thread.join(5)
            pub.undeclare()
        elapsed = time.monotonic() - t0
    assert samples and {s.heading_deg for s in samples} == {123.0}
    ts = [s.t for s in samples]
    assert ts == sorted(ts) and ts[0] > 500.0 and ts[-1] < 500.0 + elapsed


def test_no_heading_before_the_first_nor_when_stale() -> None:
    h = VehicleHeading("test", stale_s=0.2, hint=lambda: "nothing yet")
    assert h.now() is None and h.waiting_hint() == "nothing yet"
    h.offer(12.5, 370.0)
    tag = h.now()
    assert tag is not None and (tag.t, tag.heading_deg) == (12.5, 10.0)
    deadline = time.monotonic() + 5
    while h.now() is not None:
        assert time.monotonic() < deadline
        time.sleep(0.05)
    assert "stale after 0.2 s" in h.waiting_hint()
