"""MAVSDK's own offboard example, its sequence of calls unchanged, against the px4 personality.

MAVSDK-Python's `examples/offboard_position_ned.py` arms, sends ONE initial setpoint with
`set_position_ned` and calls `offboard.start()` at once, then moves the setpoint four times and
stops offboard. PX4 accepts that (its `OffboardChecks` only needs a setpoint younger than
COM_OF_LOSS_T), so must we: no retry, no warm-up. The example's altitude (5 m) is above this
building's 3 m ceiling, so the legs are scaled to the mission (1.5 m up, 3 m legs); its fixed
sleeps are replaced by waiting until the vehicle got there.
"""

from __future__ import annotations

import asyncio
import math
import socket
from typing import Any

import pytest
from fa_support import MISSION1, first
from mavsdk.asyncio import Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync, OffboardError, PositionNedYaw
from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync
from testkit import free_port

pytestmark = pytest.mark.timeout(90)

LEGS = ((0.0, 0.0, -1.5, 0.0), (3.0, 0.0, -1.5, 90.0), (3.0, 3.0, -1.5, 90.0),
        (0.0, 3.0, 0.0, 180.0))


async def example(port: int) -> dict[str, Any]:
    seen: dict[str, Any] = {"legs": []}
    async with Mavsdk(Configuration.create_manual(1, 191, True)) as sdk:
        await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        drone = await sdk.first_autopilot(timeout_s=10.0)
        assert drone is not None
        action, offboard, telemetry = ActionAsync(drone), OffboardAsync(drone), \
            TelemetryAsync(drone)
        # -- Arming
        await action.arm()
        # -- Setting initial setpoint
        await offboard.set_position_ned(PositionNedYaw(0.0, 0.0, 0.0, 0.0))
        # -- Starting offboard (the example gives up on an OffboardError: so do we)
        try:
            await offboard.start()
        except OffboardError as error:
            seen["start"] = error.result.name
            await action.disarm()
            return seen
        seen["start"] = "accepted"
        seen["mode"] = await first(telemetry.subscribe_flight_mode(),
                                   lambda m: m == FlightMode.OFFBOARD, 5)
        for n, e, d, yaw in LEGS:
            await offboard.set_position_ned(PositionNedYaw(n, e, d, yaw))

            def there(p: Any, n: float = n, e: float = e, d: float = d) -> bool:
                q = p.position
                return math.hypot(q.north_m - n, q.east_m - e, q.down_m - d) < 0.15
            pv = await first(telemetry.subscribe_position_velocity_ned(), there, 30)
            seen["legs"].append(pv.position)
        # -- Stopping offboard
        await offboard.stop()
        seen["after_stop"] = await first(telemetry.subscribe_flight_mode(),
                                         lambda m: m != FlightMode.OFFBOARD, 5)
    return seen


def test_mavsdk_offboard_example_unmodified_sequence_flies_px4(autopilot: Any) -> None:
    port = free_port(socket.SOCK_DGRAM)
    autopilot(MISSION1, "--link", f"udpout://127.0.0.1:{port}", "--speed", "4", "--no-zenoh")
    seen = asyncio.run(example(port))
    assert seen["start"] == "accepted"
    assert seen["mode"] == FlightMode.OFFBOARD
    assert len(seen["legs"]) == len(LEGS)
    last = seen["legs"][-1]
    assert last.north_m == pytest.approx(0.0, abs=0.15)
    assert last.east_m == pytest.approx(3.0, abs=0.15)
    assert seen["after_stop"] == FlightMode.HOLD
