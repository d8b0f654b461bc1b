"""The battery as the flight believes it, and the way home: the pure parts, then a real `Wire`
(both link backends) fed bad battery values by a scripted autopilot on a UDP socket."""

from __future__ import annotations

import asyncio
import logging
import math
import socket

import numpy as np
import pytest
from flight_support import FP1, FP2
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mav2
from testkit import free_port

from companion.flight.battery import (
    BatteryGauge,
    BatteryReading,
    battery_status_reading,
    sys_status_reading,
)
from companion.flight.flyer import plan_mission
from companion.flight.home_route import HomeRoute
from companion.flight.link import open_link
from companion.search.plan import KnownPlan
from sar_common.actions import ACTION_DXDY

LOG = logging.getLogger("test")
UNUSED = 65535


# -- readings ------------------------------------------------------------------------------------

def test_unknown_values_read_as_none_and_are_not_refusals() -> None:
    reading, refused = sys_status_reading(-1, UNUSED, -1, boot_s=3.0)
    assert (reading.remaining_pct, reading.voltage_v, reading.current_a) == (None, None, None)
    assert refused == [] and reading.boot_s == 3.0
    reading, refused = battery_status_reading(-1, [UNUSED] * 10, -1, 0)
    assert (reading.remaining_pct, reading.voltage_v, reading.time_remaining_s) == \
        (None, None, None)
    assert refused == []


def test_good_values_are_read_in_si_units() -> None:
    reading, refused = sys_status_reading(57, 15574, 1500)
    assert (reading.remaining_pct, reading.voltage_v, reading.current_a) == (57.0, 15.574, 15.0)
    # Cells are summed; unused ones (UINT16_MAX) skipped; time_remaining is the autopilot's own.
    reading, refused = battery_status_reading(80, [4200, 4150, 4100, 4050] + [UNUSED] * 6,
                                              2000, 300)
    assert reading.voltage_v == pytest.approx(16.5) and reading.time_remaining_s == 300
    assert refused == [] and reading.source == "BATTERY_STATUS"


@pytest.mark.parametrize(("fields", "reason"), [
    ((127, 15000, 100), "battery_remaining_out_of_range"),   # int8 max, not a percentage
    ((-100, 15000, 100), "battery_remaining_out_of_range"),
    ((math.nan, 15000, 100), "battery_remaining_out_of_range"),
    ((50, 0, 100), "battery_voltage_out_of_range"),
    ((50, math.inf, 100), "battery_voltage_out_of_range"),
    ((50, 15000, -500), "battery_current_out_of_range"),
    ((50, 15000, math.nan), "battery_current_out_of_range"),
])
def test_absurd_values_are_refused_field_by_field(fields: tuple[float, float, float],
                                                  reason: str) -> None:
    reading, refused = sys_status_reading(*fields)
    assert refused == [reason]
    kept = [v for v in (reading.remaining_pct, reading.voltage_v, reading.current_a)
            if v is not None]
    assert len(kept) == 2  # the other two fields are still believed


@settings(max_examples=300, derandomize=True, deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True),
       st.floats(allow_nan=True, allow_infinity=True),
       st.floats(allow_nan=True, allow_infinity=True),
       st.floats(allow_nan=True, allow_infinity=True))
def test_whatever_comes_in_what_is_believed_is_finite_and_plausible(
        pct: float, mv: float, ca: float, left: float) -> None:
    for reading, _ in (sys_status_reading(pct, mv, ca),
                       battery_status_reading(pct, [mv], ca, left)):
        if reading.remaining_pct is not None:
            assert 0 <= reading.remaining_pct <= 100
        if reading.voltage_v is not None:
            assert 0 < reading.voltage_v <= 100
        if reading.current_a is not None:
            assert 0 <= reading.current_a <= 500
        if reading.time_remaining_s is not None:
            assert 0 < reading.time_remaining_s <= 86400


# -- the gauge -----------------------------------------------------------------------------------

def feed(gauge: BatteryGauge, t: float, pct: float, left: float | None = None) -> None:
    gauge.add(BatteryReading(pct, None, None, left, t))


@pytest.mark.parametrize("endurance_s", [60.0, 300.0, 1200.0])
def test_the_time_left_is_never_overestimated(endurance_s: float) -> None:
    """A linear drain reported in whole percent once a second (as fake-autopilot does): at
    every reading the gauge's time to the floor is at most the true one, and half-way through
    the battery it is within 20 % of it."""
    gauge = BatteryGauge()
    floor = 20.0
    claims: dict[float, tuple[float, float]] = {}
    for t in np.arange(0.0, endurance_s * 0.8, 1.0):
        true_pct = 100.0 * (1 - t / endurance_s)
        feed(gauge, float(t), round(true_pct))
        left = gauge.seconds_to(floor)
        if left is not None:
            claims[float(t)] = (left, max(0.0, (true_pct - floor) / 100.0 * endurance_s))
    assert all(left <= true_left + 1e-9 for left, true_left in claims.values()), claims
    assert len(claims) > 0.5 * endurance_s * 0.8  # and it does claim, most of the time
    left, true_left = claims[float(round(endurance_s / 2))]
    assert left >= 0.8 * true_left


def test_no_rate_before_min_span_and_the_floor_is_the_floor() -> None:
    gauge = BatteryGauge(min_span_s=10.0)
    feed(gauge, 0.0, 90)
    feed(gauge, 5.0, 89)
    assert gauge.drain_pct_per_s() is None and gauge.seconds_to(20) is None
    assert gauge.seconds_to(89) == 0.0  # at it (one point low): due now, rate or not


def test_one_glitch_is_outvoted_by_the_median() -> None:
    gauge = BatteryGauge()
    for t, pct in ((0, 80), (10, 79), (20, 78), (21, 100), (22, 78)):
        feed(gauge, t, pct)
    assert gauge.level_pct == 78
    feed(gauge, 23, 0)                      # one reading of an empty battery
    assert gauge.level_pct == 78


def test_the_autopilots_own_estimate_counts_when_it_is_shorter() -> None:
    gauge = BatteryGauge()
    feed(gauge, 0.0, 80)
    feed(gauge, 100.0, 79, left=60.0)       # ours: 37 % at 0.02 %/s; the autopilot: 60 s
    assert gauge.seconds_to(40) == pytest.approx(60.0 * (79 - 1 - 40) / 79)


def test_a_clock_that_goes_back_starts_again() -> None:
    gauge = BatteryGauge()
    feed(gauge, 500.0, 50)
    feed(gauge, 600.0, 40)
    feed(gauge, 2.0, 40)                    # the autopilot rebooted
    assert gauge.first == (2.0, 40) and gauge.drain_pct_per_s() is None


# -- the way home --------------------------------------------------------------------------------

@pytest.mark.parametrize("mission", [FP1, FP2])
def test_the_way_home_is_the_plans_shortest_path_and_crosses_no_wall(mission: object) -> None:
    """Differential: the route's distances equal rf_world's Dijkstra (`KnownPlan.path_m`), and
    every leg is a straight run of moves the plan allows, ending at the take-off cell."""
    plan = KnownPlan.of(plan_mission(mission))  # type: ignore[arg-type]
    home = plan.start_cell
    route = HomeRoute(plan.next_state, home, plan.spacing_m)
    expect = plan.path_m(np.arange(plan.n_cells) == home)
    got = np.array([route.distance_m(c) for c in range(plan.n_cells)])
    assert np.array_equal(np.isfinite(got), np.isfinite(expect))
    assert np.allclose(got[np.isfinite(got)], expect[np.isfinite(expect)])
    rng = np.random.default_rng(0)
    reachable = np.flatnonzero(np.isfinite(expect) & plan.free)
    for cell in rng.choice(reachable, 40, replace=False):
        at, flown = int(cell), 0.0
        for target in route.legs(at):
            (ay, ax), (ty, tx) = plan.grid.cell(at), plan.grid.cell(target)
            steps = max(abs(ty - ay), abs(tx - ax))
            action = ACTION_DXDY.index((int(np.sign(tx - ax)), int(np.sign(ty - ay))))
            for _ in range(steps):   # one straight run: every sub-move allowed by the plan
                nxt = int(plan.next_state[at, action])
                assert nxt >= 0, f"leg from {plan.grid.cell(at)} crosses a wall"
                flown += plan.step_m[action]
                at = nxt
            assert at == target
        assert at == home and flown == pytest.approx(expect[cell])


def test_without_a_plan_the_way_home_is_the_way_flown() -> None:
    route = HomeRoute.learnt(n_cells=25, home=0, spacing_m=1.0)  # a 5 x 5 grid, home (0, 0)
    assert math.isinf(route.distance_m(12))
    with pytest.raises(ValueError, match="no known way home"):
        route.legs(12)
    # Flown: E, E, NE, NE (cells 0 -> 1 -> 2 -> 8 -> 14), then W to 13.
    for a, b, action in ((0, 1, 2), (1, 2, 2), (2, 8, 1), (8, 14, 1), (14, 13, 6)):
        route.add_flown(a, b, action)
    assert route.distance_m(13) == pytest.approx(1 + 2 * math.sqrt(2) + 2)
    assert route.legs(13) == [14, 2, 0]     # E, then SW twice, then W twice: merged runs
    assert route.legs(0) == []


# -- on a real socket, both backends -------------------------------------------------------------

def battery_frames(mav: mav2.MAVLink) -> list[bytes]:
    """SYS_STATUS and BATTERY_STATUS with every kind of bad value, as the autopilot (1/1)."""
    bits = 0x3

    def sys_status(pct: int, mv: int, ca: int) -> bytes:
        return bytes(mav2.MAVLink_sys_status_message(bits, bits, bits, 500, mv, ca, pct, 0, 0,
                                                     0, 0, 0, 0).pack(mav))

    def battery_status(pct: int, cells: list[int], ca: int, battery_id: int = 0,
                       left: int = 0) -> bytes:
        return bytes(mav2.MAVLink_battery_status_message(
            battery_id, 0, 1, 32767, cells + [UNUSED] * (10 - len(cells)), ca, -1, -1, pct,
            left).pack(mav))
    return [sys_status(127, 0, -500), sys_status(-100, 65534, 32767),
            battery_status(120, [0], -2), battery_status(-1, [UNUSED], -1),
            battery_status(42, [15000], 800, battery_id=1),   # another pack: not ours
            battery_status(-128, [4200] * 10, 100, left=-5)]


@pytest.mark.parametrize("backend", ["pymavlink", "mavsdk"])
async def test_bad_battery_values_on_the_wire_are_refused_and_counted(backend: str) -> None:
    port = free_port(socket.SOCK_DGRAM)
    link = open_link(backend, f"udpin://127.0.0.1:{port}", logger=LOG)  # type: ignore[arg-type]
    await link.open()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    mav = mav2.MAVLink(None, 1, 1)
    dest = ("127.0.0.1", port)
    try:
        sock.sendto(bytes(mav2.MAVLink_heartbeat_message(2, 12, 1, 0, 3, 3).pack(mav)), dest)
        sock.sendto(bytes(mav2.MAVLink_local_position_ned_message(
            7000, 0, 0, 0, 0, 0, 0).pack(mav)), dest)
        for frame in battery_frames(mav):
            sock.sendto(frame, dest)
        refused = link.wire.gate.refused

        def all_refused() -> bool:
            return sum(refused[k] for k in refused if k.startswith("battery_")) >= 9
        await link.wire.wait_for(all_refused, 5, "the battery refusals")
        assert {k: v for k, v in refused.items() if k.startswith("battery_")} == {
            "battery_remaining_out_of_range": 4, "battery_voltage_out_of_range": 2,
            "battery_current_out_of_range": 2, "battery_time_out_of_range": 1}
        st = link.state
        assert st.battery is not None and st.battery.remaining_pct is None
        assert st.battery.voltage_v == pytest.approx(42.0)   # the 10 plausible cells summed
        # A good report is believed after all that, stamped on the autopilot's clock; once a
        # BATTERY_STATUS came, SYS_STATUS no longer sets the level.
        sock.sendto(bytes(mav2.MAVLink_battery_status_message(
            0, 0, 1, 32767, [15500] + [UNUSED] * 9, 1500, -1, -1, 64, 0).pack(mav)), dest)
        sock.sendto(bytes(mav2.MAVLink_sys_status_message(3, 3, 3, 500, 15000, 100, 10, 0, 0,
                                                          0, 0, 0, 0).pack(mav)), dest)
        await link.wire.wait_for(lambda: st.sensors_health == 3 and st.battery is not None
                                 and st.battery.remaining_pct == 64, 5, "the good report")
        assert st.battery.boot_s == pytest.approx(7.0) and st.battery.current_a == 15.0
        await asyncio.sleep(0.2)                 # the library's threads still running
        assert st.battery.remaining_pct == 64 and link.heartbeat_age_s() < 3.0
    finally:
        sock.close()
        await link.close()
