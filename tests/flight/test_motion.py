"""The pure arrival / wall-block judge of a move: progress toward the target decides."""

from __future__ import annotations

import struct
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav2

from companion.flight.mavwire import Position
from companion.flight.motion import MoveMonitor, angle_diff_deg

TRACES = Path("/work/shared/traces")
MAVSDK_TRACE = TRACES / "arducopter_mavsdk_offboard.tlog"


def pos(t: float, n: float, e: float, vn: float = 0.0, ve: float = 0.0) -> Position:
    return Position(mono=t, north_m=n, east_m=e, down_m=-1.5, vn_mps=vn, ve_mps=ve,
                    vd_mps=0.0, boot_s=t)


def test_angle_diff() -> None:
    assert angle_diff_deg(359.0, 1.0) == 2.0
    assert angle_diff_deg(90.0, 270.0) == 180.0


def test_arrives_when_close_slow_and_pointing_right() -> None:
    m = MoveMonitor(1.0, 0.0, 0.0)
    assert m.update(pos(0.00, 0.5, 0.0, vn=1.0), 0.0) is None
    assert m.update(pos(0.01, 0.97, 0.0, vn=0.5), 0.0) is None  # close, still fast
    assert m.update(pos(0.02, 0.98, 0.0, vn=0.1), 20.0) is None  # close, slow, wrong heading
    assert m.update(pos(0.03, 0.99, 0.0, vn=0.1), 1.0) == "arrived"


def test_blocked_after_a_window_without_progress() -> None:
    m = MoveMonitor(1.0, 0.0, 0.0, window_s=0.25, window_updates=5)
    assert m.update(pos(0.0, 0.4, 0.0, vn=1.0), 0.0) is None
    # At t = 0.01 it reached 0.6 (progress); from then on no progress. The window needs 5
    # updates without progress and 0.25 s: update i (t = 0.01 + 0.06 i) is the i-th.
    verdicts = [m.update(pos(0.01 + 0.06 * i, 0.6, 0.0), 0.0) for i in range(6)]
    assert verdicts[:5] == [None] * 5 and verdicts[5] == "blocked"


def test_a_block_needs_the_whole_window_however_many_updates() -> None:
    """A fast telemetry stream without progress for less than `window_s` is no block yet."""
    m = MoveMonitor(1.0, 0.0, 0.0, window_s=0.25)
    m.update(pos(0.0, 0.4, 0.0, vn=1.0), 0.0)
    m.update(pos(0.01, 0.6, 0.0), 0.0)
    # One update every 6 ms after the last progress at t = 0.01.
    verdicts = [m.update(pos(0.01 + 0.006 * k, 0.6, 0.0), 0.0) for k in range(1, 44)]
    assert verdicts[:41] == [None] * 41  # k <= 41: 0.246 s
    assert verdicts[41] == "blocked"     # k = 42: 0.252 s


def test_creeping_toward_the_target_is_not_a_block() -> None:
    """Slow, but closing in by more than `progress_m` a window: never blocked."""
    m = MoveMonitor(1.0, 0.0, 0.0, window_s=0.25)
    assert all(m.update(pos(0.05 * k, 0.002 * k, 0.0, vn=0.04), 0.0) is None
               for k in range(100))


def test_moving_without_closing_in_is_a_block() -> None:
    """Sliding sideways, slowly, as along a wall: no progress toward the target."""
    m = MoveMonitor(1.0, 0.0, 0.0, window_s=0.25)
    m.update(pos(0.0, 0.2, 0.0, vn=0.5), 0.0)
    verdicts = [m.update(pos(0.05 * k, 0.2, 0.01 * k, ve=0.1), 0.0) for k in range(1, 12)]
    assert "blocked" in verdicts


def test_standing_still_while_turning_is_not_a_block() -> None:
    m = MoveMonitor(0.0, 0.0, 90.0)
    m.update(pos(0.0, -0.5, 0.0), 10.0)
    assert all(m.update(pos(0.1 * i, -0.5, 0.0), 10.0 + i) is None for i in range(1, 20))


@pytest.mark.parametrize("settled_m", [0.058, 0.2])
def test_settling_a_few_centimetres_off_is_an_arrival(settled_m: float) -> None:
    """Regression: ArduCopter settled 5.8 cm from a setpoint and stood still; with only the
    5 cm tolerance that was judged a wall block."""
    m = MoveMonitor(1.0, 0.0, 0.0, arrival_tol_m=0.05, settled_tol_m=0.25)
    m.update(pos(0.0, 0.5, 0.0, vn=0.5), 0.0)
    verdicts = [m.update(pos(0.01 + 0.05 * i, 1.0 - settled_m, 0.0), 0.0) for i in range(10)]
    assert verdicts[-1] == "arrived" and "blocked" not in verdicts
    old = MoveMonitor(1.0, 0.0, 0.0, arrival_tol_m=0.05, settled_tol_m=0.05)
    old.update(pos(0.0, 0.5, 0.0, vn=0.5), 0.0)
    assert [old.update(pos(0.01 + 0.05 * i, 1.0 - settled_m, 0.0), 0.0)
            for i in range(10)][-1] == "blocked"


def test_stopped_beyond_the_settle_tolerance_is_a_block() -> None:
    m = MoveMonitor(1.0, 0.0, 0.0, settled_tol_m=0.25)
    m.update(pos(0.0, 0.2, 0.0, vn=0.5), 0.0)
    verdicts = [m.update(pos(0.01 + 0.05 * i, 0.7, 0.0), 0.0) for i in range(10)]
    assert verdicts[-1] == "blocked"


def _trace_positions(path: Path) -> tuple[list[tuple[float, float, float]],
                                          list[Position]]:
    """The setpoints (time, N, E) the companion sent and every LOCAL_POSITION_NED, from a
    tlog (8-byte big-endian microseconds, then one frame)."""
    data = path.read_bytes()
    parser = mav2.MAVLink(None)
    parser.robust_parsing = True
    setpoints: list[tuple[float, float, float]] = []
    positions: list[Position] = []
    i = 0
    while i + 10 < len(data):
        (t_us,) = struct.unpack(">Q", data[i:i + 8])
        i += 8
        length = 10 + data[i + 1] + 2 + (13 if data[i + 2] & 1 else 0)
        for msg in parser.parse_buffer(data[i:i + length]) or []:
            t = t_us / 1e6
            if msg.get_type() == "SET_POSITION_TARGET_LOCAL_NED":
                if not setpoints or setpoints[-1][1:] != (msg.x, msg.y):
                    setpoints.append((t, msg.x, msg.y))
            elif msg.get_type() == "LOCAL_POSITION_NED":
                positions.append(Position(t, msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz,
                                          msg.time_boot_ms / 1000))
        i += length
    return setpoints, positions


@pytest.mark.skipif(not MAVSDK_TRACE.exists(), reason="the recorded ArduCopter traces")
@pytest.mark.parametrize("offset_m", [0.0, 0.058, 0.12])
def test_real_arducopter_moves_are_arrivals(offset_m: float) -> None:
    """The recorded ArduCopter SITL (MAVSDK offboard, two moves of 3 m and 2 m) judged move by
    move: each is an arrival, also with the setpoint moved `offset_m` beyond where the real
    controller came to rest (the 5.8 cm it once settled off); never a wall block."""
    setpoints, positions = _trace_positions(MAVSDK_TRACE)
    assert len(setpoints) == 2
    for k, (t0, n, e) in enumerate(setpoints):
        t1 = setpoints[k + 1][0] if k + 1 < len(setpoints) else positions[-1].mono
        judge = MoveMonitor(n + offset_m, e, 0.0)
        verdict = None
        for p in positions:
            if t0 < p.mono <= t1:
                verdict = judge.update(p, None)
                if verdict is not None:
                    break
        assert verdict == "arrived", (k, judge.error_m)
