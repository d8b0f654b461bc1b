"""Link failsafes over the wire, in wall-clock seconds: PX4 offboard setpoint loss (Hold, then
Land) and companion heartbeat loss (Land), flown by pymavlink."""

from __future__ import annotations

import math
import time
from typing import Any

import pytest
from fa_mavclient import Client
from fa_support import MISSION1, free_udp_port

pytestmark = pytest.mark.timeout(60)
PX4_HOLD, PX4_LAND, PX4_OFFBOARD = 50593792, 100925440, 393216


def test_px4_offboard_loss_holds_then_lands(autopilot: Any) -> None:
    port = free_udp_port()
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
        c.wait("HEARTBEAT", lambda m: m.custom_mode == PX4_OFFBOARD)
        c.stream = None                                    # the companion goes quiet
        t0 = time.monotonic()
        c.wait("HEARTBEAT", lambda m: m.custom_mode == PX4_HOLD, timeout=5)
        t_hold = time.monotonic() - t0
        c.wait("HEARTBEAT", lambda m: m.custom_mode == PX4_LAND, timeout=5)
        t_land = time.monotonic() - t0
        assert 0.9 < t_hold < 1.6 and 2.3 < t_land < 3.5, (t_hold, t_land)   # wall seconds
        c.wait("EXTENDED_SYS_STATE", lambda m: m.landed_state == 1, timeout=15)
    finally:
        c.close()


def test_companion_heartbeat_loss_lands(autopilot: Any) -> None:
    port = free_udp_port()
    c = Client(port)
    autopilot(MISSION1, "--personality", "ardupilot", "--link", f"udpout://127.0.0.1:{port}",
              "--speed", "5", "--no-zenoh", "--companion-timeout", "1.5")
    try:
        c.connect()
        c.set_interval(32, 10)
        assert c.command(176, 1, 4).result == 0 and c.command(400, 1).result == 0
        assert c.command(22, 0, 0, 0, 0, 0, 0, 1.5).result == 0
        c.wait("LOCAL_POSITION_NED", lambda m: abs(m.z + 1.5) < 0.05, timeout=10)
        c.send_heartbeats = False
        t0 = time.monotonic()
        c.wait("STATUSTEXT", lambda m: m.text.startswith("Failsafe: companion heartbeat lost"),
               timeout=5)
        assert time.monotonic() - t0 > 0.4   # waited for the (wall-clock) timeout
        c.wait("HEARTBEAT", lambda m: m.custom_mode == 9, already=True)
    finally:
        c.close()
