"""The real MAVSDK 4.x native binding flies the px4 personality (docs/DESIGN.md section 6,
MAVLINK.md)."""

from __future__ import annotations

import asyncio
import math
import socket
from typing import Any

import pytest
from fa_support import MISSION1, first, retry
from mavsdk.asyncio import Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync, OffboardError, PositionNedYaw
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync
from testkit import free_port

pytestmark = pytest.mark.timeout(90)


async def fly(port: int) -> dict[str, Any]:
    seen: dict[str, Any] = {}
    async with Mavsdk(Configuration.create_manual(1, 191, True)) as sdk:
        await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = await sdk.first_autopilot(timeout_s=10.0)
        assert system is not None
        tel, act, off = TelemetryAsync(system), ActionAsync(system), OffboardAsync(system)
        par = ParamAsync(system)
        health = await first(tel.subscribe_health(), lambda h: h.is_local_position_ok
                             and h.is_home_position_ok and h.is_armable, 10)
        seen["health"] = health
        seen["takeoff_alt"] = await act.get_takeoff_altitude()
        seen["MIS_TAKEOFF_ALT"] = await par.get_param_float("MIS_TAKEOFF_ALT")
        await act.set_takeoff_altitude(1.2)
        await act.arm()
        await first(tel.subscribe_armed(), bool, 5)
        await act.takeoff()
        await first(tel.subscribe_in_air(), bool, 10)
        pv = await first(tel.subscribe_position_velocity_ned(),
                         lambda p: abs(p.position.down_m + 1.2) < 0.1, 15)
        seen["hover"] = pv.position
        seen["mode_after_takeoff"] = await first(tel.subscribe_flight_mode(),
                                                 lambda m: m == FlightMode.HOLD, 5)
        # With --offboard-warmup 1, offboard refuses until setpoints have streamed for a second
        # (PX4's docs' advice; the default is PX4's code: one recent setpoint, see
        # test_mavsdk_offboard_example.py).
        await off.set_position_ned(PositionNedYaw(0.0, 0.0, -1.2, 0.0))
        try:
            await off.start()
            seen["early_start"] = "accepted"
        except OffboardError as exc:
            seen["early_start"] = exc.result.name
        await retry(off.start, 5)
        seen["mode_offboard"] = await first(tel.subscribe_flight_mode(),
                                            lambda m: m == FlightMode.OFFBOARD, 5)
        for n, e, yaw in ((3.0, 0.0, 0.0), (3.0, 2.0, 90.0)):
            await off.set_position_ned(PositionNedYaw(n, e, -1.2, yaw))
            def arrived(p: Any, n: float = n, e: float = e) -> bool:
                return math.hypot(p.position.north_m - n, p.position.east_m - e) < 0.1
            pv = await first(tel.subscribe_position_velocity_ned(), arrived, 20)
        seen["leg_end"] = pv.position
        seen["heading"] = (await first(tel.subscribe_heading(),
                                       lambda h: abs(h.heading_deg - 90) < 3, 10)).heading_deg
        seen["global"] = await tel.position()
        await act.land()
        seen["mode_land"] = await first(tel.subscribe_flight_mode(),
                                        lambda m: m == FlightMode.LAND, 5)
        await first(tel.subscribe_in_air(), lambda a: not a, 20)
        await first(tel.subscribe_armed(), lambda a: not a, 20)
        seen["landed"] = (await tel.position_velocity_ned()).position
    return seen


def test_mavsdk_flies_px4_offboard(autopilot: Any) -> None:
    port = free_port(socket.SOCK_DGRAM)
    autopilot(MISSION1, "--link", f"udpout://127.0.0.1:{port}", "--speed", "4", "--no-zenoh",
              "--offboard-warmup", "1")
    seen = asyncio.run(fly(port))
    assert seen["health"].is_global_position_ok
    assert seen["takeoff_alt"] == pytest.approx(1.5)          # mission uav.altitude_m
    assert seen["MIS_TAKEOFF_ALT"] == pytest.approx(1.5)
    assert abs(seen["hover"].north_m) < 0.05 and abs(seen["hover"].east_m) < 0.05
    assert seen["early_start"] != "accepted"
    assert seen["leg_end"].north_m == pytest.approx(3.0, abs=0.1)
    assert seen["leg_end"].east_m == pytest.approx(2.0, abs=0.1)
    assert seen["heading"] == pytest.approx(90, abs=3)
    assert abs(seen["global"].relative_altitude_m - 1.2) < 0.15
    assert seen["landed"].down_m > -0.05
