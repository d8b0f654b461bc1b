"""Unit and property tests of the pure core: kinematics, the wall rule, the state machine."""

from __future__ import annotations

import math
from typing import Any, Literal

import pytest
from fa_support import MISSIONS
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from fake_autopilot import personality as pers
from fake_autopilot.config import AutopilotConfig, parse_link_url
from fake_autopilot.core import Autopilot
from fake_autopilot.errors import LinkUrlError
from fake_autopilot.params import ParamStore
from fake_autopilot.personality import Behaviour
from fake_autopilot.physics import Guidance, GuidanceKind, Kinematics, Limits
from fake_autopilot.protocol import Command, Heartbeat, PositionTarget
from fake_autopilot.setpoints import Setpoint, SetpointKind
from rf_world.geometry import FloorPlanGeometry
from rf_world.mission import load_mission
from sar_common.mav.ids import MavResult as Result
from sar_common.mav.ids import ParamType

MISSION_OBJS = [load_mission(p) for p in MISSIONS]
GEOMS = [FloorPlanGeometry(m.floorplan) for m in MISSION_OBJS]


def make(personality: Literal["px4", "ardupilot"] = "px4", **cfg: Any) -> Autopilot:
    return Autopilot(MISSION_OBJS[0], AutopilotConfig(personality=personality, **cfg))


def run(ap: Autopilot, seconds: float, wall: float = 0.0, dt: float = 0.01) -> None:
    for _ in range(int(round(seconds / dt))):
        ap.step(dt, wall)


# ---- the wall rule on every physics step -----------------------------------------------
@settings(max_examples=40, deadline=None)
@given(k=st.integers(0, len(MISSIONS) - 1), fx=st.floats(0.02, 0.98), fy=st.floats(0.02, 0.98),
       cmds=st.lists(st.tuples(st.floats(-6, 6), st.floats(-6, 6)), min_size=1, max_size=6))
def test_no_controller_output_enters_a_wall(k: int, fx: float, fy: float,
                                            cmds: list[tuple[float, float]]) -> None:
    mission, geo = MISSION_OBJS[k], GEOMS[k]
    w, h = mission.floorplan.size_m
    r = mission.uav.radius_m
    start = (fx * w, fy * h)
    assume(geo.clearance(start) > r + 0.01)    # a start the vehicle may occupy
    kin = Kinematics(geo, start, r, 3.0, Limits(speed_h_mps=6.0, accel_h_mps2=8.0))
    kin.d = -1.5
    for vn, ve in cmds:
        for _ in range(40):
            kin.step(0.05, Guidance(GuidanceKind.VELOCITY, vn=vn, ve=ve))
            assert geo.clearance(kin.plan_xy()) >= r, (start, kin.plan_xy())


@pytest.mark.parametrize("k", range(len(MISSIONS)))
def test_position_control_stops_where_the_wall_rule_says(k: int) -> None:
    mission, geo = MISSION_OBJS[k], GEOMS[k]
    r = mission.uav.radius_m
    sx, sy = mission.uav.start
    hits = 0
    for deg in range(0, 360, 30):
        a = math.radians(deg)
        target = (sx + 30 * math.sin(a), sy + 30 * math.cos(a))
        expect, blocked = geo.stop_point((sx, sy), target, r)
        kin = Kinematics(geo, (sx, sy), r, 3.0, Limits(speed_h_mps=3.0))
        kin.d = -1.5
        go = Guidance(GuidanceKind.POSITION, target[1] - sy, target[0] - sx, -1.5)
        for _ in range(3000):
            res = kin.step(0.01, go)
            hits += res.blocked
        got = kin.plan_xy()
        if blocked:
            assert math.dist(got, expect) < 0.02, (deg, got, expect)
        assert geo.clearance(got) >= r
    assert hits > 0


def test_speed_and_acceleration_limits() -> None:
    geo = GEOMS[0]
    kin = Kinematics(geo, (25, 5), 0.3, 3.0, Limits(speed_h_mps=1.0, accel_h_mps2=2.0))
    kin.d = -1.5
    prev = 0.0
    for _ in range(500):
        kin.step(0.01, Guidance(GuidanceKind.POSITION, 20.0, 0.0, -1.5))
        v = math.hypot(kin.vn, kin.ve)
        assert v <= 1.0 + 1e-9
        assert abs(v - prev) <= 2.0 * 0.01 + 1e-9
        prev = v


def test_yaw_turns_at_limited_rate_toward_the_setpoint() -> None:
    kin = Kinematics(GEOMS[0], (25, 5), 0.3, 3.0, Limits())
    kin.d = -1.5
    for _ in range(50):
        kin.step(0.01, Guidance(GuidanceKind.POSITION, 0, 0, -1.5, yaw_rad=math.pi / 2))
    assert 0 < kin.yaw <= math.radians(90) * 0.5 + 1e-9
    for _ in range(300):
        kin.step(0.01, Guidance(GuidanceKind.POSITION, 0, 0, -1.5, yaw_rad=math.pi / 2))
    assert kin.yaw == pytest.approx(math.pi / 2, abs=1e-3)


# ---- modes and heartbeat fields (MAVLINK.md numbers) --------------------------------------
def test_px4_custom_modes() -> None:
    p = pers.build("px4", 1.5, 1.0)
    assert p.mode_of[Behaviour.POSITION] == 393216
    assert p.mode_of[Behaviour.HOLD] == 50593792
    assert p.mode_of[Behaviour.RTL] == 84148224
    assert p.mode_of[Behaviour.LAND] == 100925440
    assert p.mode_of[Behaviour.TAKEOFF] == 33816576
    assert p.behaviour(196608) == Behaviour.MANUAL and p.behaviour(17039360) == Behaviour.READY
    assert p.base_mode(393216, armed=True) == 129


def test_copter_modes_and_base_mode() -> None:
    p = pers.build("ardupilot", 1.5, 1.0)
    assert [p.mode_of[b] for b in (Behaviour.POSITION, Behaviour.RTL, Behaviour.LAND)] == [4, 6, 9]
    assert p.base_mode(0, False) == 81 and p.base_mode(4, False) == 89
    assert p.base_mode(4, True) == 217 and p.base_mode(17, True) == 217


@pytest.mark.parametrize("ptype,value", [(ParamType.INT32, 123456), (ParamType.INT8, -5),
                                         (ParamType.REAL32, 2.5), (ParamType.UINT16, 65535)])
def test_param_encodings_round_trip(ptype: int, value: float) -> None:
    import struct
    def store(name: str) -> ParamStore:
        p = pers.build(name, 1.5, 1.0)
        return ParamStore(p.params, bytewise=p.param_bytewise,
                          index_on_named_read=p.echo_index_on_named_read)
    for name in ("px4", "ardupilot"):
        params = store(name)
        wire = params.encode(value, ptype)
        assert params.decode(struct.pack("<f", wire), ptype) == pytest.approx(value)
    if ptype == ParamType.INT32:   # bytewise: the int's bytes, not its value
        assert store("px4").encode(value, ptype) != value


# ---- state machine ---------------------------------------------------------------------
def cmd(command: int, *params: float) -> Command:
    p = (list(params) + [0.0] * 7)[:7]
    return Command(1, 191, command, tuple(p), 1, 1)  # type: ignore[arg-type]


def sp(n: float, e: float, d: float, mask: int = 3576) -> PositionTarget:
    return PositionTarget(1, 191, 1, 1, 1, mask, n, e, d, 0, 0, 0, 0, 0)


def acks(ap: Autopilot) -> list[int]:
    out = [m.fields["result"] for _, m in ap.outbox if m.name == "COMMAND_ACK"]
    ap.outbox.clear()
    return out


def _px4_hovering(**overrides: float) -> Autopilot:
    ap = make("px4", **overrides)
    ap.handle(cmd(400, 1), 0, 0.0)
    ap.handle(cmd(22, 0, 0, 0, math.nan, math.nan, math.nan, math.nan), 0, 0.0)
    run(ap, 5)
    v = ap.vehicle
    assert v.behaviour == Behaviour.HOLD and v.kin.altitude_m == pytest.approx(1.5, abs=0.05)
    acks(ap)
    return ap


def test_px4_offboard_takes_one_recent_setpoint_then_fails_safe_hold_then_land() -> None:
    """PX4's OffboardChecks: OFFBOARD is available while the last setpoint is younger than
    COM_OF_LOSS_T (1 s); there is no warm-up in its code."""
    ap = _px4_hovering(offboard_loss_land_s=5.0)
    v = ap.vehicle
    t = 10.0
    ap.handle(cmd(176, 1, 6), 0, t)                 # no setpoint ever: refused
    assert acks(ap) == [Result.TEMPORARILY_REJECTED]
    ap.handle(sp(0, 0, -1.5), 0, t)                 # one setpoint ...
    ap.handle(cmd(176, 1, 6), 0, t + 1.5)           # ... but older than COM_OF_LOSS_T
    assert acks(ap) == [Result.TEMPORARILY_REJECTED]
    t += 2.0
    ap.handle(sp(2, 0, -1.5), 0, t)                 # one fresh setpoint: enough
    ap.handle(cmd(176, 129, 6), 0, t + 0.01)
    assert acks(ap) == [Result.ACCEPTED] and ap.vehicle.behaviour == Behaviour.POSITION
    run(ap, 0.5, wall=t + 0.5)    # within COM_OF_LOSS_T: still offboard
    assert ap.vehicle.behaviour == Behaviour.POSITION
    run(ap, 0.1, wall=t + 1.2)    # setpoints lost: hold
    assert ap.vehicle.behaviour == Behaviour.HOLD and ap.vehicle.flying
    run(ap, 0.1, wall=t + 7.0)    # still lost after the hold: land
    assert ap.vehicle.behaviour == Behaviour.LAND
    run(ap, 10, wall=t + 8.0)
    assert not v.flying and not v.armed     # landed and disarmed (COM_DISARM_LAND)


def test_px4_offboard_warmup_option_needs_a_stream_that_lasted() -> None:
    ap = _px4_hovering(offboard_warmup_s=1.0)
    t = 10.0
    ap.handle(sp(0, 0, -1.5), 0, t)
    ap.handle(cmd(176, 1, 6), 0, t)
    assert acks(ap) == [Result.TEMPORARILY_REJECTED]
    for _ in range(25):           # 20 Hz for 1.25 s
        t += 0.05
        ap.handle(sp(2, 0, -1.5), 0, t)
    ap.handle(cmd(176, 129, 6), 0, t)
    assert acks(ap) == [Result.ACCEPTED] and ap.vehicle.behaviour == Behaviour.POSITION


def test_companion_heartbeat_loss_lands() -> None:
    ap = make("ardupilot", companion_timeout_s=3.0)
    ap.handle(Heartbeat(1, 191, 18, 8), 0, 0.0)
    ap.handle(cmd(176, 1, 4), 0, 0.0)
    ap.handle(cmd(400, 1), 0, 0.0)
    ap.handle(cmd(22, 0, 0, 0, 0, 0, 0, 1.5), 0, 0.0)
    run(ap, 5, wall=2.0)
    assert ap.vehicle.flying and ap.vehicle.behaviour == Behaviour.POSITION
    run(ap, 0.1, wall=3.5)
    assert ap.vehicle.behaviour == Behaviour.LAND


def test_guided_target_persists_and_waits_for_takeoff() -> None:
    ap = make("ardupilot")
    ap.handle(cmd(176, 1, 4), 0, 0.0)
    ap.handle(cmd(400, 1), 0, 0.0)
    ap.handle(sp(0, 0, -1.5), 0, 0.0)
    run(ap, 3)
    assert ap.vehicle.kin.altitude_m == 0.0        # armed on the ground: setpoints do not lift it
    ap.handle(cmd(22, 0, 0, 0, 0, 0, 0, 1.5), 0, 3.0)
    run(ap, 6, wall=3.0)
    ap.handle(sp(3, 0, -2.0), 0, 9.0)      # one single target, then silence
    run(ap, 20, wall=100.0)
    k = ap.vehicle.kin
    assert (k.n, k.d) == (pytest.approx(3.0, abs=0.05), pytest.approx(-2.0, abs=0.05))
    assert ap.vehicle.behaviour == Behaviour.POSITION


def test_ardupilot_auto_disarm_after_disarm_delay() -> None:
    ap = make("ardupilot")
    ap.handle(cmd(400, 1), 0, 0.0)
    run(ap, 9.9)
    assert ap.vehicle.armed
    run(ap, 0.2)
    assert not ap.vehicle.armed


def test_low_battery_returns_then_lands() -> None:
    ap = make("px4", battery_endurance_s=100.0, battery_start_pct=20.0)
    ap.handle(cmd(400, 1), 0, 0.0)
    ap.handle(cmd(22, 0, 0, 0, math.nan, math.nan, math.nan, math.nan), 0, 0.0)
    run(ap, 4)
    ap.vehicle.target = Setpoint(SetpointKind.POSITION, 3, 0, -1.5)
    run(ap, 12)
    assert ap.vehicle.behaviour in (Behaviour.RTL, Behaviour.LAND)
    run(ap, 30)
    assert not ap.vehicle.flying


def test_a_battery_empty_in_the_air_is_counted_and_told() -> None:
    """With its own battery failsafes off, the vehicle can run empty in the air: counted once
    (`out_of_battery_in_air`, what `companion sil` reports and must stay 0) and told."""
    ap = make("px4", battery_endurance_s=100.0, battery_start_pct=8.0)
    ap.params["BAT_CRIT_THR"] = 0.0
    ap.params["BAT_EMERGEN_THR"] = 0.0
    ap.handle(cmd(400, 1), 0, 0.0)
    ap.handle(cmd(22, 0, 0, 0, math.nan, math.nan, math.nan, math.nan), 0, 0.0)
    run(ap, 4)
    assert ap.vehicle.flying and ap.vehicle.out_of_battery_in_air == 0
    run(ap, 6)
    assert ap.vehicle.battery.fraction == 0 and ap.vehicle.out_of_battery_in_air == 1
    run(ap, 2)
    assert ap.vehicle.out_of_battery_in_air == 1  # once per flight, not once per step
    texts = [m.fields["text"] for _, m in ap.outbox if m.name == "STATUSTEXT"]
    assert "Battery empty in the air" in texts


def test_unknown_command_is_unsupported_and_other_systems_ignored() -> None:
    ap = make("px4")
    ap.handle(cmd(31000), 0, 0.0)
    assert acks(ap) == [Result.UNSUPPORTED]
    ap.handle(Command(1, 191, 400, (1, 0, 0, 0, 0, 0, 0), 7, 1), 0, 0.0)
    assert acks(ap) == [] and not ap.vehicle.armed and ap.counters["other_system"] == 1


@pytest.mark.parametrize("url,mode,port", [("udpout://127.0.0.1:14540", "out", 14540),
                                           ("udpin://0.0.0.0:0", "in", 0),
                                           ("udp:127.0.0.1:14550", "in", 14550),
                                           ("udpout:127.0.0.1:14540?bind=14580", "out", 14540),
                                           ("udpout://companion:14540", "out", 14540),
                                           ("tcp:127.0.0.1:5760", "out", 5760),
                                           ("tcpin://0.0.0.0:5760", "in", 5760)])
def test_link_urls(url: str, mode: str, port: int) -> None:
    spec = parse_link_url(url)
    assert (spec.mode, spec.port) == (mode, port)
    assert spec.transport == ("tcp" if url.startswith("tcp") else "udp")


@pytest.mark.parametrize("url", ["sctp://1.2.3.4:5", "udpout://127.0.0.1", "udpin://no_host!:5",
                                 "udpout://127.0.0.1:0", "udpout://127.0.0.1:99999", "garbage",
                                 "tcp://host:0", "tcpin://0.0.0.0:1?bind=3"])
def test_bad_link_urls(url: str) -> None:
    with pytest.raises(LinkUrlError):
        parse_link_url(url)


def test_reposition_rtl_and_hold() -> None:
    ap = make("px4")
    ap.handle(cmd(400, 1), 0, 0.0)
    ap.handle(cmd(22, 0, 0, 0, math.nan, math.nan, math.nan, math.nan), 0, 0.0)
    run(ap, 4)
    acks(ap)
    lat0, lon0, alt0 = ap.vehicle.origin
    lat = lat0 + math.degrees(3.0 / 6378137.0)          # 3 m north
    c = Command(1, 191, 192, (-1, 1, 0, math.nan, lat * 1e7, lon0 * 1e7, alt0 + 2.0), 1, 1,
                is_int=True, frame=0)
    ap.handle(c, 0, 1.0)
    assert acks(ap) == [Result.ACCEPTED] and ap.vehicle.behaviour == Behaviour.HOLD
    run(ap, 8)
    assert (ap.vehicle.kin.n, ap.vehicle.kin.e, ap.vehicle.kin.d) == (pytest.approx(3.0, abs=0.05),
                                              pytest.approx(0.0, abs=0.05),
                                              pytest.approx(-2.0, abs=0.05))
    ap.handle(cmd(20), 0, 2.0)                            # RTL: straight home, then land
    assert acks(ap) == [Result.ACCEPTED] and ap.vehicle.behaviour == Behaviour.RTL
    run(ap, 20)
    assert not ap.vehicle.flying and math.hypot(ap.vehicle.kin.n, ap.vehicle.kin.e) < 0.3
    # a reposition outside the building is refused, with a STATUSTEXT
    ap2 = make("px4")
    ap2.handle(cmd(400, 1), 0, 0.0)
    ap2.handle(cmd(22, 0, 0, 0, math.nan, math.nan, math.nan, math.nan), 0, 0.0)
    run(ap2, 4)
    far = Command(1, 191, 192, (-1, 1, 0, math.nan, (lat0 + 0.01) * 1e7, lon0 * 1e7, alt0 + 2),
                  1, 1, is_int=True, frame=0)
    ap2.outbox.clear()
    ap2.handle(far, 0, 1.0)
    texts = [m.fields["text"] for _, m in ap2.outbox if m.name == "STATUSTEXT"]
    assert acks(ap2) == [Result.DENIED] and "Setpoint refused: outside the building" in texts


def test_gps_origin_and_external_estimates_accepted() -> None:
    from fake_autopilot.protocol import Accepted, GpsGlobalOrigin
    ap = make("ardupilot")
    ap.handle(GpsGlobalOrigin(1, 191, 1, 473977420, 85455940, 488000), 0, 0.0)
    echoed = [m for _, m in ap.outbox if m.name == "GPS_GLOBAL_ORIGIN"]
    assert echoed and echoed[0].fields["latitude"] == 473977420
    gpi = ap.build(33)
    assert gpi is not None and gpi.fields["lat"] == 473977420 and gpi.fields["alt"] == 488000
    for name in ("ODOMETRY", "VISION_POSITION_ESTIMATE"):
        ap.handle(Accepted(1, 191, name), 0, 0.0)
    assert ap.counters["rx_Accepted"] == 2
    ap.handle(GpsGlobalOrigin(1, 191, 1, 2_000_000_000, 0, 0), 0, 0.0)   # 200 deg: refused
    assert ap.vehicle.origin[0] == pytest.approx(47.397742)


def test_every_streamable_message_has_a_builder() -> None:
    from fake_autopilot.messages import BUILDERS
    from fake_autopilot.protocol import STREAM_IDS
    from sar_common.mav.ids import MsgId
    assert set(BUILDERS) | {MsgId.HEARTBEAT, MsgId.AUTOPILOT_VERSION} == set(STREAM_IDS)
    ap = make("px4")
    assert all(ap.build(mid) is not None for mid in BUILDERS
               if mid != MsgId.POSITION_TARGET_LOCAL_NED)       # that one only in OFFBOARD


@pytest.mark.parametrize("flag,streams", [(False, False), (True, True)])
def test_ardupilot_streams_unprompted_only_when_asked_to(flag: bool, streams: bool) -> None:
    from sar_common.mav.ids import MsgId
    ap = make("ardupilot", ardupilot_streams=flag)
    ap.streams.add_link(0)
    due = {mid for _, mid in ap.streams.due(0.0, 1.0)}
    assert (MsgId.LOCAL_POSITION_NED in due) == streams
    assert bool(due) == streams
