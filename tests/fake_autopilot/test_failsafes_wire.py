"""Link failsafes over the wire, in wall-clock seconds: PX4 offboard setpoint loss (Hold, then
Land) and companion heartbeat loss (Land), flown by pymavlink. What is waited on is the mode the
heartbeat shows, never the wording of a STATUSTEXT."""

from __future__ import annotations

import math
import socket
import time
from typing import Any

import pytest
from fa_support import MISSION1, Client
from testkit import free_port

from sar_common.mav.modes import CopterMode, Px4Mode

pytestmark = pytest.mark.timeout(60)


def test_px4_offboard_loss_holds_then_lands(autopilot: Any) -> None:
    port = free_port(socket.SOCK_DGRAM)
    c = Client(port)
    autopilot(MISSION1, "--link", f"udpout://127.0.0.1:{port}", "--speed", "5", "--no-zenoh",
              "--offboard-loss-land", "1.5")
    try:
        c.connect()
        assert c.command(400, 1).result == 0
        assert c.command(22, 0, 0, 0, math.nan, math.nan, math.nan, math.nan).result == 0
        c.wait("LOCAL_POSITION_NED", lambda m: abs(m.z + 1.5) < 0.05, timeout=10)
        c.stream = lambda: c.position_target(1.0, 0.0, -1.5)
        for _ in range(40):
            if c.command(176, 1, 6).result == 0:
                break
            c.wait("HEARTBEAT")
        c.wait("HEARTBEAT", lambda m: m.custom_mode == Px4Mode.OFFBOARD)
        c.stream = None                                    # the companion goes quiet
        t0 = time.monotonic()
        c.wait("HEARTBEAT", lambda m: m.custom_mode == Px4Mode.AUTO_LOITER, timeout=5)
        t_hold = time.monotonic() - t0
        c.wait("HEARTBEAT", lambda m: m.custom_mode == Px4Mode.AUTO_LAND, timeout=5)
        t_land = time.monotonic() - t0
        assert 0.9 < t_hold < 1.6 and 2.3 < t_land < 3.5, (t_hold, t_land)   # wall seconds
        c.wait("EXTENDED_SYS_STATE", lambda m: m.landed_state == 1, timeout=15)
    finally:
        c.close()


def test_companion_heartbeat_loss_lands(autopilot: Any) -> None:
    port = free_port(socket.SOCK_DGRAM)
    c = Client(port)
    autopilot(MISSION1, "--personality", "ardupilot", "--link", f"udpout://127.0.0.1:{port}",
              "--speed", "5", "--no-zenoh", "--companion-timeout", "1.5")
    try:
        c.connect()
        c.set_interval(32, 10)
        assert c.command(176, 1, CopterMode.GUIDED).result == 0
        assert c.command(400, 1).result == 0
        assert c.command(22, 0, 0, 0, 0, 0, 0, 1.5).result == 0
        c.wait("LOCAL_POSITION_NED", lambda m: abs(m.z + 1.5) < 0.05, timeout=10)
        c.send_heartbeats = False
        t0 = time.monotonic()
        c.wait("HEARTBEAT", lambda m: m.custom_mode == CopterMode.LAND, timeout=5)
        # The last heartbeat went out at most 1 s before t0: the 1.5 s (wall) timeout ran.
        assert time.monotonic() - t0 > 0.4
        assert c.received("STATUSTEXT", lambda m: "companion heartbeat lost" in m.text)
    finally:
        c.close()
