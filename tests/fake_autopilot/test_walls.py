"""A setpoint behind a wall: the drone flies toward it and stops at the wall, in every mission,
with both personalities, flown by pymavlink. Refused setpoints cause no motion."""

from __future__ import annotations

import math
import socket
from pathlib import Path
from typing import Any

import pytest
from fa_support import MISSIONS, Client
from testkit import free_port

from rf_world.geometry import FloorPlanGeometry
from rf_world.mission import Mission, load_mission

pytestmark = pytest.mark.timeout(90)


def blocked_target(mission: Mission) -> tuple[tuple[float, float], tuple[float, float]]:
    """A plan-frame target behind a wall from the start, and where the wall rule stops."""
    geo = FloorPlanGeometry(mission.floorplan)
    sx, sy = mission.uav.start
    w, h = mission.floorplan.size_m
    r = mission.uav.radius_m
    for dist in (4.0, 6.0, 8.0, 10.0, 14.0, 20.0, 30.0, 40.0, 50.0):
        for k in range(36):
            a = math.radians(10 * k)
            tx, ty = sx + dist * math.sin(a), sy + dist * math.cos(a)
            if not (1 < tx < w - 1 and 1 < ty < h - 1):
                continue
            stop, blocked = geo.stop_point((sx, sy), (tx, ty), r)
            if blocked and math.dist(stop, (sx, sy)) > 1.5:
                return (tx, ty), stop
    raise AssertionError(f"{mission.name}: no blocked target found near the start")


@pytest.fixture(params=["ardupilot", "px4"])
def personality(request: pytest.FixtureRequest) -> str:
    return str(request.param)


def take_off(c: Client, personality: str, alt: float) -> None:
    c.connect()
    for mid, hz in ((32, 20), (245, 4)):
        c.set_interval(mid, hz)
    if personality == "ardupilot":
        assert c.command(176, 1, 4).result == 0
        assert c.command(400, 1).result == 0
        assert c.command(22, 0, 0, 0, 0, 0, 0, alt).result == 0
    else:
        assert c.command(400, 1).result == 0
        assert c.command(22, 0, 0, 0, math.nan, math.nan, math.nan, math.nan).result == 0
    c.wait("LOCAL_POSITION_NED", lambda m: abs(m.z + alt) < 0.05, timeout=15)


def start_offboard(c: Client, n: float, e: float, d: float) -> None:
    """PX4: stream setpoints, then switch once the stream is old enough (ACK 0)."""
    c.stream = lambda: c.position_target(n, e, d)
    for _ in range(40):
        if c.command(176, 1, 6, 0).result == 0:
            return
        c.wait("HEARTBEAT")
    raise AssertionError("OFFBOARD never accepted")


def goto(c: Client, personality: str, n: float, e: float, d: float) -> None:
    if personality == "ardupilot":
        c.position_target(n, e, d)
    else:
        c.stream = lambda: c.position_target(n, e, d)


def settle(c: Client, moved_from: tuple[float, float] | None = None, timeout: float = 30) -> Any:
    """The first LOCAL_POSITION_NED at rest (after having moved away from `moved_from`)."""
    def at_rest(m: Any) -> bool:
        if math.hypot(m.vx, m.vy) > 0.005:
            return False
        return moved_from is None or math.hypot(m.x - moved_from[0], m.y - moved_from[1]) > 1
    return c.wait("LOCAL_POSITION_NED", at_rest, timeout=timeout)


@pytest.mark.parametrize("mission_path", MISSIONS, ids=[p.stem for p in MISSIONS])
def test_setpoint_behind_wall_stops_at_wall(mission_path: Path, personality: str,
                                            autopilot: Any) -> None:
    mission = load_mission(mission_path)
    geo = FloorPlanGeometry(mission.floorplan)
    (tx, ty), (ex, ey) = blocked_target(mission)
    x0, y0 = mission.uav.start
    alt = mission.uav.altitude_m
    port = free_port(socket.SOCK_DGRAM)
    c = Client(port)
    autopilot(mission_path, "--personality", personality, "--link",
              f"udpout://127.0.0.1:{port}", "--speed", "10", "--no-zenoh", "--max-speed", "2")
    try:
        take_off(c, personality, alt)
        if personality == "px4":
            start_offboard(c, 0.0, 0.0, -alt)
        goto(c, personality, ty - y0, tx - x0, -alt)
        nv = c.wait("NAMED_VALUE_INT", lambda m: m.name == "WALLHITS", timeout=30)
        assert nv.value == 1
        assert c.received("STATUSTEXT", lambda m: m.text.startswith("Wall: stopped at x="))
        pos = settle(c, (0.0, 0.0))
        x, y = x0 + pos.y, y0 + pos.x
        assert math.hypot(x - ex, y - ey) < 0.05, ((x, y), (ex, ey))
        clearance = geo.clearance((x, y))
        assert mission.uav.radius_m - 1e-5 <= clearance < mission.uav.radius_m + 0.02  # float32
        assert not geo.inside_wall([(x, y)])[0]
        assert c.param_value("FAKE_WALL_HITS", bytewise=personality == "px4") == 1
        # it stays there: the next samples do not creep through
        for _ in range(10):
            m = c.wait("LOCAL_POSITION_NED")
            assert math.hypot(x0 + m.y - ex, y0 + m.x - ey) < 0.05
    finally:
        c.close()


@pytest.mark.parametrize("bad", [
    ("outside the building", (500.0, 0.0, -1.5)),
    ("NaN or absurd", (math.nan, 0.0, -1.5)),
    ("NaN or absurd", (1e9, 1e9, -1.5)),
    ("altitude outside floor..ceiling", (1.0, 0.0, -50.0)),
])
def test_refused_setpoints_do_not_move(bad: tuple[str, tuple[float, float, float]],
                                       autopilot: Any) -> None:
    why, (n, e, d) = bad
    port = free_port(socket.SOCK_DGRAM)
    c = Client(port)
    autopilot(MISSIONS[0], "--personality", "ardupilot", "--link",
              f"udpout://127.0.0.1:{port}", "--speed", "10", "--no-zenoh")
    try:
        take_off(c, "ardupilot", 1.5)
        c.position_target(n, e, d)
        c.wait_param("FAKE_SP_REFUSED", lambda v: v >= 1, bytewise=False)
        assert c.param("FAKE_SP_REFUSED").param_value == 1
        assert c.received("STATUSTEXT", lambda m: m.text == f"Setpoint refused: {why}")
        for _ in range(10):
            m = c.wait("LOCAL_POSITION_NED")
            assert math.hypot(m.x, m.y) < 0.02 and abs(m.z + 1.5) < 0.05
    finally:
        c.close()
