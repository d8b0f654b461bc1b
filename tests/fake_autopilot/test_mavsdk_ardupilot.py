"""MAVSDK 4.x against the ardupilot personality, the way it flies a real ArduCopter: rates
must be asked for, offboard maps to GUIDED, offboard.stop() to BRAKE (reported as HOLD)."""

from __future__ import annotations

import asyncio
import math
import socket
from typing import Any

import pytest
from fa_support import MISSION1, first
from mavsdk.asyncio import Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync, PositionNedYaw
from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync
from testkit import free_port

pytestmark = pytest.mark.timeout(60)


async def fly(port: int) -> dict[str, Any]:
    seen: dict[str, Any] = {}
    async with Mavsdk(Configuration.create_manual(1, 191, True)) as sdk:
        await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = await sdk.first_autopilot(timeout_s=10.0)
        assert system is not None
        tel, act, off = TelemetryAsync(system), ActionAsync(system), OffboardAsync(system)
        for set_rate in (tel.set_rate_position_velocity_ned, tel.set_rate_position,
                         tel.set_rate_health, tel.set_rate_in_air, tel.set_rate_home):
            await set_rate(10.0)
        await first(tel.subscribe_health(), lambda h: h.is_local_position_ok
                    and h.is_home_position_ok and h.is_armable, 10)
        seen["mode_boot"] = await first(tel.subscribe_flight_mode(), lambda m: True, 5)
        await act.arm()
        await act.set_takeoff_altitude(1.5)
        await act.takeoff()
        await first(tel.subscribe_position_velocity_ned(),
                    lambda p: abs(p.position.down_m + 1.5) < 0.1, 15)
        await off.set_position_ned(PositionNedYaw(0.0, 0.0, -1.5, 0.0))
        await off.start()
        seen["mode_offboard"] = await first(tel.subscribe_flight_mode(),
                                            lambda m: m == FlightMode.OFFBOARD, 5)
        await off.set_position_ned(PositionNedYaw(3.0, 1.0, -1.5, 45.0))
        seen["end"] = (await first(tel.subscribe_position_velocity_ned(),
                                   lambda p: math.hypot(p.position.north_m - 3,
                                                        p.position.east_m - 1) < 0.1, 20)).position
        await off.stop()
        seen["mode_stop"] = await first(tel.subscribe_flight_mode(),
                                        lambda m: m == FlightMode.HOLD, 5)
        await act.land()
        await first(tel.subscribe_armed(), lambda a: not a, 30)
    return seen


def test_mavsdk_flies_ardupilot_guided(autopilot: Any) -> None:
    port = free_port(socket.SOCK_DGRAM)
    autopilot(MISSION1, "--personality", "ardupilot", "--link", f"udpout://127.0.0.1:{port}",
              "--speed", "4", "--no-zenoh")
    seen = asyncio.run(fly(port))
    assert seen["mode_boot"] == FlightMode.STABILIZED
    assert seen["end"].down_m == pytest.approx(-1.5, abs=0.1)
