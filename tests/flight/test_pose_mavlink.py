"""`rf-world serve --pose-from mavlink:URL`: the receiver follows an autopilot's
LOCAL_POSITION_NED and ATTITUDE instead of the Zenoh ground truth, as beside a real PX4 or
ArduPilot SITL. Here our autopilot stands in for one with its Zenoh pose switched off
(`--no-zenoh`): the receiver is the only way the companion gets RSS, and the search must still
find the victim (so poses, frame and heading are right)."""

from __future__ import annotations

import math
import socket
from pathlib import Path

import pytest
from conftest import FP2
from flight_support import FLY_NO_RF_WORLD, Mosquitto, Proc
from testkit import console_script, free_port, wait_until

from companion.sil import PoseWatcher
from sar_common.mav.pose_reader import plan_pose

pytestmark = pytest.mark.timeout(240)


def test_plan_frame_of_design_section_2() -> None:
    # N = y - y0, E = x - x0, D = -z; yaw in rad -> heading in degrees clockwise from north.
    assert plan_pose(3.0, 2.0, -1.5, math.pi / 2, (25.0, 5.0)) == (27.0, 8.0, 1.5, 90.0)
    assert plan_pose(0.0, 0.0, 0.0, -math.pi / 2, (1.0, 1.0))[3] == pytest.approx(270.0)


@pytest.mark.parametrize(("personality", "backend", "pose_link"), [
    ("ardupilot", "pymavlink", "udp"),      # ArduPilot streams only when asked: we ask
    ("px4", "mavsdk", "tcp"),
])
def test_search_with_pose_from_mavlink(tmp_path: Path, policies: dict[str, Path],
                                       personality: str, backend: str, pose_link: str) -> None:
    uav = f"m{personality}"
    z_rf = free_port()
    mav = free_port(socket.SOCK_DGRAM)
    pose_port = free_port(socket.SOCK_DGRAM) if pose_link == "udp" else free_port()
    rf_url, ap_url = (f"udpin://127.0.0.1:{pose_port}", f"udpout://localhost:{pose_port}") \
        if pose_link == "udp" else (f"tcp:127.0.0.1:{pose_port}",
                                    f"tcpin://127.0.0.1:{pose_port}")
    broker = Mosquitto()
    broker.start()
    procs: list[Proc] = []
    try:
        procs.append(Proc([console_script("rf-world"), "serve", str(FP2), "--uav", uav,
                           "--zenoh-listen", f"tcp/127.0.0.1:{z_rf}",
                           "--pose-from", f"mavlink:{rf_url}"], tmp_path / "rf.log"))
        # The receiver's JIT warm-up can outlast the companion's RSS timeout on a busy
        # machine: fly once its liveliness token is up (it is declared once samples can flow).
        watcher = PoseWatcher([f"tcp/127.0.0.1:{z_rf}"], uav)
        try:
            wait_until(lambda: "rf-world" in watcher.alive, 120, "rf-world's token")
        finally:
            watcher.close()
        procs.append(Proc([console_script("fake-autopilot"), str(FP2), "--personality",
                           personality, "--speed", "20", "--no-zenoh", "--tlog", "none",
                           "--link", f"udpout://127.0.0.1:{mav}", "--link", ap_url],
                          tmp_path / "ap.log"))
        fly = Proc([*FLY_NO_RF_WORLD, "--policy", str(policies["floorplan2"]), "--mission",
                    str(FP2), "--link", f"udpin://127.0.0.1:{mav}", "--backend", backend,
                    "--uav", uav, "--mqtt", broker.url, "--zenoh-connect",
                    f"tcp/127.0.0.1:{z_rf}", "--out", str(tmp_path / "out"),
                    "--connect-timeout-s", "60"], tmp_path / "fly.log")
        procs.append(fly)
        code = fly.wait(200)
        assert code == 0, fly.text()[-3000:] + procs[0].text()[-2000:]   # 0: victim found
    finally:
        for p in reversed(procs):
            p.stop()
        broker.stop()


@pytest.mark.parametrize(("args", "needle"), [
    (("--pose-from", "serial"), "--pose-from: expected zenoh or mavlink:URL"),
    (("--pose-from", "mavlink:sctp://x:1"), "--pose-from mavlink:sctp://x:1"),
    (("--pose-from", "mavlink:udpin://0.0.0.0:0", "--mavlink-signing-key", "/no/key"),
     "--mavlink-signing-key /no/key"),
    (("--mavlink-signing-key", "/no/key"), "needs --pose-from mavlink"),
])
def test_bad_pose_source_is_exit_2(args: tuple[str, ...], needle: str) -> None:
    import subprocess
    out = subprocess.run([console_script("rf-world"), "serve", str(FP2), *args],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert needle in out.stdout + out.stderr and "Traceback" not in out.stderr


def test_the_wait_warning_names_the_real_source() -> None:
    """Issue 17: with --pose-from mavlink the warning blamed the Zenoh pose key and
    fake-autopilot; it names the source and asks the MAVLink reader why."""
    from rf_world.serve import pose_wait_warning

    zenoh_text = pose_wait_warning("sar/uav1/sim/pose", 3.0, arrived=False, uav="uav1",
                                   hint=None)
    assert zenoh_text.startswith("no pose has arrived from sar/uav1/sim/pose for 3.0 s")
    assert "fake-autopilot" in zenoh_text
    mav_text = pose_wait_warning("MAVLink udpin://0.0.0.0:14551", 3.0, arrived=False,
                                 uav="uav1", hint=lambda: "EKF3 not ready")
    assert mav_text == "no pose has arrived from MAVLink udpin://0.0.0.0:14551 for 3.0 s: " \
                       "EKF3 not ready"


def test_the_mavlink_reader_says_why_no_pose_comes() -> None:
    """Nothing heard, then ATTITUDE but no LOCAL_POSITION_NED (ArduCopter before EKF3 has a
    position): each gets its own cause, from what the reader really received."""
    import logging
    import time

    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    from sar_common.mav.links import LinkUrl
    from sar_common.mav.pose_reader import MavlinkPose

    port = free_port(socket.SOCK_DGRAM)
    reader = MavlinkPose(LinkUrl.parse(f"udpin://127.0.0.1:{port}"), origin_xy=(0.0, 0.0),
                         on_pose=lambda pose: None, logger=logging.getLogger("test"))
    reader.start()
    try:
        assert "nothing heard from the autopilot" in reader.waiting_hint()
        autopilot = mavlink.MAVLink(None, 1, 1)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            deadline = time.monotonic() + 10
            while reader.stats.attitudes == 0:
                assert time.monotonic() < deadline, "the reader never took the ATTITUDE"
                s.sendto(autopilot.attitude_encode(1000, 0.0, 0.0, 1.0, 0, 0, 0).pack(autopilot),
                         ("127.0.0.1", port))
                time.sleep(0.05)
        hint = reader.waiting_hint()
        assert "no LOCAL_POSITION_NED yet" in hint and "EKF3" in hint, hint
    finally:
        reader.stop()
