"""The process shell: Zenoh ground truth and liveliness, the tlog, the CLI's exit status."""

from __future__ import annotations

import math
import queue
import socket
import subprocess
import time
from pathlib import Path
from typing import Any

import pytest
import zenoh
from fa_support import MISSION1, Client
from pymavlink import mavutil
from testkit import PY, REPO, console_script, free_port

from sar_common.zenoh import Pose, alive_key, pose_key, zenoh_config

pytestmark = pytest.mark.timeout(60)


def test_zenoh_pose_and_liveliness(autopilot: Any) -> None:
    zport = free_port()
    uav = f"t{zport}"
    port = free_port(socket.SOCK_DGRAM)
    c = Client(port)
    autopilot(MISSION1, "--personality", "ardupilot", "--speed", "4", "--uav", uav,
              "--zenoh-listen", f"tcp/127.0.0.1:{zport}", "--link", f"udpout://127.0.0.1:{port}")
    samples: queue.Queue[bytes] = queue.Queue()
    session = zenoh.open(zenoh_config([f"tcp/127.0.0.1:{zport}"], []))
    try:
        sub = session.declare_subscriber(pose_key(uav),
                                         lambda s: samples.put(bytes(s.payload.to_bytes())))
        poses: list[Pose] = []
        deadline = time.monotonic() + 15
        while len(poses) < 60 and time.monotonic() < deadline:
            try:
                poses.append(Pose.from_json(samples.get(timeout=0.5)))
            except queue.Empty:
                continue
        assert len(poses) >= 60
        dts = [b.t - a.t for a, b in zip(poses, poses[1:], strict=False)]
        assert max(dts) <= 0.05 + 1e-6 and min(dts) > 0          # >= 20 Hz sim, in order
        assert all(b.seq > a.seq for a, b in zip(poses, poses[1:], strict=False))
        x0, y0 = (25.0, 5.0)                                       # missions/floorplan1 start
        assert (poses[-1].x, poses[-1].y, poses[-1].z) == (pytest.approx(x0), pytest.approx(y0),
                                                           pytest.approx(0.0))
        tokens = [r.ok.key_expr for r in session.liveliness().get(f"sar/{uav}/alive/**")
                  if r.ok is not None]
        assert alive_key(uav, "fake-autopilot") in [str(k) for k in tokens]
        # the pose follows the flight (plan frame: x east, y north, z up)
        c.connect()
        assert c.command(176, 1, 4).result == 0 and c.command(400, 1).result == 0
        assert c.command(22, 0, 0, 0, 0, 0, 0, 1.5).result == 0
        c.position_target(2.0, 1.0, -1.5, yaw=math.pi / 2)   # 2 m north, 1 m east
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            c.recv(0.01)
            try:
                p = Pose.from_json(samples.get(timeout=0.05))
            except queue.Empty:
                continue
            if math.hypot(p.x - (x0 + 1), p.y - (y0 + 2)) < 0.05 and abs(p.z - 1.5) < 0.05 and (
                    abs(p.heading_deg - 90) < 1):
                break
        else:
            raise AssertionError("pose never reached the target")
        sub.undeclare()
    finally:
        session.close()
        c.close()


def test_tlog_is_readable_by_mavlogdump(autopilot: Any) -> None:
    port = free_port(socket.SOCK_DGRAM)
    c = Client(port)
    run = autopilot(MISSION1, "--personality", "px4", "--no-zenoh", "--speed", "5",
                    "--link", f"udpout://127.0.0.1:{port}")
    c.connect()
    assert c.command(512, 148).result == 0
    c.wait("LOCAL_POSITION_NED")
    c.close()
    run.stop()
    # pymavlink's own reader, then the mavlogdump.py tool
    log = mavutil.mavlink_connection(str(run.tlog))
    kinds = set()
    while (m := log.recv_match()) is not None:
        kinds.add((m.get_type(), m.get_srcComponent()))
    assert {("HEARTBEAT", 1), ("COMMAND_ACK", 1), ("AUTOPILOT_VERSION", 1),
            ("COMMAND_LONG", 191), ("HEARTBEAT", 191)} <= kinds
    dump = console_script("mavlogdump.py")
    out = subprocess.run([PY, dump, "--types", "COMMAND_ACK", str(run.tlog)],
                         capture_output=True, text=True, timeout=30, check=True)
    assert "COMMAND_ACK" in out.stdout and "command : 512" in out.stdout


def test_default_links_are_px4_sitl_ports() -> None:
    from fake_autopilot.cli import build_parser, config_from_args
    cfg = config_from_args(build_parser().parse_args([str(MISSION1)]))
    assert [(lk.mode, lk.host, lk.port) for lk in cfg.links] == [
        ("out", "127.0.0.1", 14540), ("out", "127.0.0.1", 14550)]


@pytest.mark.parametrize("args,needle", [
    (["missing.yaml"], "missing.yaml"),
    ([str(MISSION1), "--link", "sctp://1.2.3.4:5"], "--link"),
    ([str(MISSION1), "--speed", "0"], "--speed"),
    ([str(MISSION1), "--personality", "inav"], "--personality"),
])
def test_bad_input_exits_2(args: list[str], needle: str, tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nfloorplan: {size_m: [10, 10]}\nvictim: {position: [5, 5]}\n"
                   "uav: {start: [1, 1], radius_m: -1}\n")
    for argv in (args, [str(bad)]):
        p = subprocess.run([PY, "-m", "fake_autopilot.cli", *argv, "--tlog", "none"],
                           capture_output=True, text=True, timeout=30, cwd=REPO)
        assert p.returncode == 2, p.stderr
    p = subprocess.run([PY, "-m", "fake_autopilot.cli", *args], capture_output=True,
                       text=True, timeout=30, cwd=REPO)
    assert needle in p.stderr
    p = subprocess.run([PY, "-m", "fake_autopilot.cli", str(bad)],
                       capture_output=True, text=True, timeout=30, cwd=REPO)
    assert "radius_m" in p.stderr
