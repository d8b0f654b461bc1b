"""The vehicle's telemetry is checked where it enters: unknown autopilots, positions that are
not finite or jump faster than a vehicle flies are refused and counted; no arming without a
sane position. The pure gate, then a real `Wire` and link on a UDP socket fed by a scripted
autopilot (pymavlink frames as sysid 1 / compid 1)."""

from __future__ import annotations

import asyncio
import logging
import math
import socket

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mav2
from testkit import free_port

from companion.flight.link import LinkError, open_link
from companion.flight.telemetry_gate import PositionFix, TelemetryGate

LOG = logging.getLogger("test")


def fix(n: float, e: float = 0.0, d: float = -1.5, t: float = 0.0,
        v: float = 0.0) -> PositionFix:
    return PositionFix(n, e, d, v, 0.0, 0.0, t)


def test_only_the_known_autopilots_are_the_autopilot() -> None:
    gate = TelemetryGate()
    assert gate.autopilot(12) and gate.autopilot(3)
    assert not gate.autopilot(99) and not gate.autopilot(0)
    assert gate.refused["heartbeat_unknown_autopilot"] == 2


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_positions_are_refused(bad: float) -> None:
    gate = TelemetryGate()
    for p in (fix(bad), fix(0.0, bad), fix(0.0, d=bad), fix(0.0, v=bad)):
        assert not gate.position(p)
    assert gate.refused["position_not_finite"] == 4
    assert not gate.yaw(bad) and gate.refused["attitude_not_finite"] == 1


def test_absurd_positions_are_refused() -> None:
    gate = TelemetryGate()
    assert not gate.position(fix(1e30)) and not gate.position(fix(1e4))
    assert not gate.position(fix(0.0, v=1e3))
    assert gate.refused["position_out_of_range"] == 3


def test_a_jump_faster_than_the_vehicle_flies_is_refused() -> None:
    gate = TelemetryGate(max_speed_mps=20.0, slack_m=0.5)
    assert gate.position(fix(0.0, t=10.0))
    assert gate.position(fix(1.0, t=10.1))              # 10 m/s: fine
    assert not gate.position(fix(57.0, t=10.2))         # 560 m/s: refused
    assert gate.position(fix(1.5, t=10.3))              # back on the track
    assert gate.refused["position_jump"] == 1


def test_an_estimator_reset_is_believed_after_a_run_that_agrees() -> None:
    gate = TelemetryGate(reset_after=5)
    assert gate.position(fix(0.0, t=1.0))
    verdicts = [gate.position(fix(100.0 + 0.01 * k, t=1.1 + 0.1 * k)) for k in range(6)]
    assert verdicts == [False] * 4 + [True, True] and gate.resets == 1


def test_a_restarted_autopilot_starts_a_new_track() -> None:
    gate = TelemetryGate()
    assert gate.position(fix(30.0, t=500.0))
    assert gate.position(fix(0.0, d=0.0, t=2.0))        # its clock went back: rebooted


@settings(max_examples=200, derandomize=True, deadline=None)
@given(st.lists(st.tuples(st.floats(allow_nan=True, allow_infinity=True),
                          st.floats(allow_nan=True, allow_infinity=True),
                          st.floats(allow_nan=True, allow_infinity=True),
                          st.floats(min_value=0, max_value=1e6)), max_size=30))
def test_whatever_comes_in_what_is_believed_is_finite_and_plausible(
        values: list[tuple[float, float, float, float]]) -> None:
    gate = TelemetryGate()
    for n, e, d, t in values:
        p = PositionFix(n, e, d, 0.0, 0.0, 0.0, t)
        if gate.position(p):
            assert all(math.isfinite(v) and abs(v) < 1e4 for v in (n, e, d))


# -- on a real socket --------------------------------------------------------------------------

class ScriptedAutopilot:
    """Sends frames as the autopilot (1/1) to the companion's udpin port; records commands."""

    def __init__(self, port: int) -> None:
        self.dest = ("127.0.0.1", port)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setblocking(False)
        self.mav = mav2.MAVLink(None, 1, 1)
        self.commands: list[int] = []

    def send(self, msg: object) -> None:
        self.sock.sendto(bytes(msg.pack(self.mav)), self.dest)  # type: ignore[attr-defined]

    def heartbeat(self, autopilot: int = 12, base_mode: int = 1) -> None:
        self.send(mav2.MAVLink_heartbeat_message(2, autopilot, base_mode, 0, 3, 3))

    def healthy(self) -> None:
        bits = 0x3 | 0x10000000  # gyro, accel, PREARM_CHECK
        self.send(mav2.MAVLink_sys_status_message(bits, bits, bits, 500, 12000, -1, 90, 0, 0,
                                                  0, 0, 0, 0))

    def position(self, n: float, t_ms: int) -> None:
        self.send(mav2.MAVLink_local_position_ned_message(t_ms, n, 0.0, 0.0, 0, 0, 0))

    def drain(self) -> None:
        parser = mav2.MAVLink(None)
        parser.robust_parsing = True
        while True:
            try:
                data = self.sock.recv(65535)
            except BlockingIOError:
                return
            for m in parser.parse_buffer(data) or []:
                if m.get_type() == "COMMAND_LONG":
                    self.commands.append(m.command)


async def test_the_wire_refuses_type_99_and_non_finite_positions() -> None:
    port = free_port(socket.SOCK_DGRAM)
    link = open_link("pymavlink", f"udpin://127.0.0.1:{port}", logger=LOG)
    await link.open()
    ap = ScriptedAutopilot(port)
    try:
        ap.heartbeat(autopilot=99)
        ap.position(math.nan, 1000)
        ap.position(1e30, 1000)
        await link.wire.wait_for(lambda: sum(link.wire.gate.refused.values()) >= 3, 5, "refusals")
        assert link.state.heartbeat_mono is None and link.position is None
        ap.heartbeat(autopilot=12)
        ap.position(0.5, 1100)
        ap.position(60.0, 1200)  # 595 m/s
        await link.wire.wait_for(lambda: link.wire.gate.refused["position_jump"] == 1, 5, "jump")
        assert link.state.personality == "px4"
        assert link.position is not None and link.position.north_m == 0.5
        assert dict(link.wire.gate.refused) == {"heartbeat_unknown_autopilot": 1,
                                                "position_not_finite": 1,
                                                "position_out_of_range": 1, "position_jump": 1}
    finally:
        await link.close()


async def test_no_arming_without_a_sane_position() -> None:
    """A healthy autopilot whose every position is NaN: `Pilot.take_off` fails on the health
    checks, and no arm command ever leaves the companion."""
    from flight_support import FP2

    from companion.flight.mission_file import FlightMission
    from companion.flight.mqtt import BrokerUrl, Reporter
    from companion.flight.options import FlightOptions
    from companion.flight.pilot import Pilot
    from companion.flight.recorder import FlightRecorder
    from companion.flight.result import Tally

    port = free_port(socket.SOCK_DGRAM)
    link = open_link("pymavlink", f"udpin://127.0.0.1:{port}", logger=LOG)
    await link.open()
    ap = ScriptedAutopilot(port)
    grid = FlightMission.load(FP2).grid()
    reporter = Reporter(url=BrokerUrl.parse("mqtt://127.0.0.1:1"), uav="t", logger=LOG)
    recorder = FlightRecorder(reporter=reporter, link=link, grid=grid,
                              tally=Tally(threshold_dbm=math.nan), log_path=None)
    pilot = Pilot(link=link, grid=grid, options=FlightOptions(prepare_timeout_s=1.0),
                  recorder=recorder, logger=LOG)

    async def autopilot() -> None:
        t = 0
        while True:
            t += 50
            ap.heartbeat()
            ap.healthy()
            ap.position(math.nan, t)
            ap.drain()
            await asyncio.sleep(0.02)

    task = asyncio.create_task(autopilot())
    try:
        await link.wait_vehicle(5)
        with pytest.raises(LinkError) as err:
            await pilot.take_off()
        assert err.value.step == "health"
        assert link.wire.gate.refused["position_not_finite"] > 10
        await asyncio.sleep(0.1)
        ap.drain()
        assert ap.commands, "the scripted autopilot heard nothing from the companion"
        assert 400 not in ap.commands  # MAV_CMD_COMPONENT_ARM_DISARM never sent
    finally:
        task.cancel()
        await link.close()


async def test_another_sender_cannot_pose_as_the_vehicle_nor_garble_its_frames() -> None:
    """The vehicle (A) is followed; B claims to be it: refused, our frames still go to A; B's
    half frame does not swallow A's next one (one decoder per sender)."""
    port = free_port(socket.SOCK_DGRAM)
    link = open_link("pymavlink", f"udpin://127.0.0.1:{port}", logger=LOG)
    await link.open()
    a, b = ScriptedAutopilot(port), ScriptedAutopilot(port)
    try:
        a.heartbeat(autopilot=12)
        await link.wire.wait_for(lambda: link.state.heartbeat_mono is not None, 5, "A")
        b.heartbeat(autopilot=3)
        await link.wire.wait_for(
            lambda: link.wire.gate.refused["vehicle_from_another_sender"] == 1, 5, "B refused")
        assert link.state.personality == "px4"
        b.sock.sendto(b"\xfd\x09\x00\x00", b.dest)  # the start of a frame, never finished
        first = link.state.heartbeat_mono
        a.heartbeat(autopilot=12)
        await link.wire.wait_for(lambda: link.state.heartbeat_mono != first, 5, "A again")
        link.wire.send_msg(link.wire.mav.heartbeat_encode(18, 8, 0, 0, 4))
        for _ in range(100):
            try:
                got = a.sock.recv(65535)
                break
            except BlockingIOError:
                await asyncio.sleep(0.01)
        else:
            raise AssertionError("our heartbeat did not reach the vehicle")
        assert got[0] == 0xFD
        with pytest.raises(BlockingIOError):
            b.sock.recv(65535)
    finally:
        await link.close()
