"""pymavlink flies the ardupilot personality: GUIDED, arm, take off, position targets, land."""

from __future__ import annotations

import math
import socket
from collections.abc import Iterator
from typing import Any

import pytest
from fa_support import MISSION1, Client
from testkit import free_port

from sar_common.mav.modes import CopterMode

pytestmark = pytest.mark.timeout(90)

GUIDED, LAND, STABILIZE = CopterMode.GUIDED, CopterMode.LAND, CopterMode.STABILIZE


@pytest.fixture
def ardupilot(autopilot: Any) -> Iterator[Client]:
    port = free_port(socket.SOCK_DGRAM)
    client = Client(port)
    autopilot(MISSION1, "--personality", "ardupilot", "--link", f"udpout://127.0.0.1:{port}",
              "--speed", "5", "--no-zenoh")
    yield client
    client.close()


def test_guided_takeoff_targets_land(ardupilot: Client) -> None:
    c = ardupilot
    hb = c.connect()
    assert (hb.type, hb.autopilot, hb.custom_mode, hb.base_mode, hb.system_status) == (
        2, 3, STABILIZE, 81, 3)
    for mid, hz in ((32, 10), (245, 2), (1, 2), (33, 5), (85, 4)):
        c.set_interval(mid, hz)
    assert c.command(176, 1, GUIDED).result == 0
    hb = c.wait("HEARTBEAT", lambda m: m.custom_mode == GUIDED)
    assert hb.base_mode == 89
    assert c.command(22, 0, 0, 0, 0, 0, 0, 1.5).result == 4      # disarmed: FAILED
    assert c.command(400, 1).result == 0
    c.wait("HEARTBEAT", lambda m: m.base_mode & 128 and m.system_status == 3)
    assert c.command(22, 0, 0, 0, 0, 0, 0, 1.5).result == 0
    c.wait("HEARTBEAT", lambda m: m.system_status == 4)
    c.wait("EXTENDED_SYS_STATE", lambda m: m.landed_state == 2, timeout=10)
    c.wait("LOCAL_POSITION_NED", lambda m: abs(m.z + 1.5) < 0.05, timeout=10)
    # one single target persists: no streaming needed
    c.position_target(3.0, 0.0, -1.5)
    pos = c.wait("LOCAL_POSITION_NED", lambda m: math.hypot(m.x - 3, m.y) < 0.05, timeout=15)
    tgt = c.wait("POSITION_TARGET_LOCAL_NED")
    assert (tgt.type_mask, tgt.x, tgt.z) == (3576, pytest.approx(3.0), pytest.approx(-1.5))
    # yaw ignored: the vehicle faces the direction of travel (east = 90 deg)
    c.position_target(3.0, 2.0, -1.5)
    c.wait("LOCAL_POSITION_NED", lambda m: math.hypot(m.x - 3, m.y - 2) < 0.05, timeout=15)
    att = c.wait("GLOBAL_POSITION_INT")
    assert abs(att.hdg / 100 - 90) < 10
    # yaw given (mask 2552)
    c.position_target(3.0, 2.0, -1.5, yaw=math.pi)
    c.set_interval(30, 10)
    c.wait("ATTITUDE", lambda m: abs(abs(m.yaw) - math.pi) < 0.05, timeout=10)
    # land: mode LAND at once, touch down, auto disarm, mode stays LAND
    assert c.command(21).result == 0
    c.wait("HEARTBEAT", lambda m: m.custom_mode == LAND)
    c.wait("EXTENDED_SYS_STATE", lambda m: m.landed_state == 1, timeout=20)
    hb = c.wait("HEARTBEAT", lambda m: not m.base_mode & 128, timeout=10)
    assert (hb.custom_mode, hb.base_mode, hb.system_status) == (LAND, 89, 3)
    assert c.received("STATUSTEXT", lambda m: m.text == "Disarming motors")   # as recorded
    pos = c.wait("LOCAL_POSITION_NED")
    assert pos.z > -0.05 and math.hypot(pos.x - 3, pos.y - 2) < 0.1


def test_nothing_streams_until_asked(ardupilot: Client) -> None:
    c = ardupilot
    c.connect()
    # A few heartbeats go by: nothing but heartbeats (and maybe STATUSTEXT) on the link.
    for _ in range(2):
        c.wait("HEARTBEAT", lambda m: m.get_srcComponent() == 1, timeout=3)
    kinds = {m.get_type() for m in c.seen}
    assert kinds <= {"HEARTBEAT", "STATUSTEXT", "PARAM_VALUE", "TIMESYNC"}, kinds
    ack = c.command(510, 32)
    assert ack.result == 0
    mi = next(m for m in c.seen if m.get_type() == "MESSAGE_INTERVAL")
    assert (mi.message_id, mi.interval_us) == (32, -1)
    c.set_interval(32, 10)
    c.wait("LOCAL_POSITION_NED")


def test_commands_params_and_modes(ardupilot: Client) -> None:
    c = ardupilot
    c.connect()
    assert c.command(31000).result == 3                         # UNSUPPORTED
    assert c.command(176, 1, 99).result == 4                    # no such mode
    c.wait("STATUSTEXT", lambda m: m.text == "No such mode 99", already=True)
    ack = c.command(512, 148)
    assert ack.result == 0
    av = c.wait("AUTOPILOT_VERSION", already=True)
    assert av.flight_sw_version == 0x04070000 and av.capabilities & 0x2000
    assert c.param("DISARM_DELAY").param_value == 10
    assert c.param("MAV_SYSID").param_index == 65535
    # SET_MODE message: no ACK, an extra heartbeat at once
    c.mav.set_mode_send(1, 1, GUIDED)
    c.wait("HEARTBEAT", lambda m: m.custom_mode == GUIDED)
    c.mav.param_set_send(1, 1, b"LAND_SPEED", 80, 4)
    assert c.wait("PARAM_VALUE", lambda m: m.param_id == "LAND_SPEED").param_value == 80
    c.mav.mission_request_list_send(1, 1, 0)
    assert c.wait("MISSION_COUNT").count == 0
    c.mav.param_request_list_send(1, 1)
    first = c.wait("PARAM_VALUE", lambda m: m.param_index == 0)
    assert first.param_id == "FORMAT_VERSION" and first.param_value == 120
    count = first.param_count
    c.wait("PARAM_VALUE", lambda m: m.param_index == count - 1)
    assert not any(m.get_type() == "COMMAND_ACK" and m.command == 11 for m in c.seen)
