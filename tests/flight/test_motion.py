"""The pure arrival / wall-block judge of a move."""

from __future__ import annotations

from companion.flight.mavwire import Position
from companion.flight.motion import MoveMonitor, angle_diff_deg


def pos(t: float, n: float, e: float, vn: float = 0.0) -> Position:
    return Position(mono=t, north_m=n, east_m=e, down_m=-1.5, vn_mps=vn, ve_mps=0.0,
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


def test_blocked_after_standing_still_short() -> None:
    m = MoveMonitor(1.0, 0.0, 0.0, still_s=0.25)
    assert m.update(pos(0.0, 0.4, 0.0, vn=1.0), 0.0) is None
    # t = 0.01 it got there (moved); still from t = 0.06; 0.25 s later, at t = 0.31: blocked.
    verdicts = [m.update(pos(0.01 + 0.05 * i, 0.6, 0.0), 0.0) for i in range(7)]
    assert verdicts[:6] == [None] * 6 and verdicts[6] == "blocked"


def test_a_block_needs_still_s_of_standing_still_however_many_updates() -> None:
    """The motion alone decides: a fast telemetry stream standing still for less than
    `still_s` is no block yet (whatever an autopilot might have said about a wall)."""
    m = MoveMonitor(1.0, 0.0, 0.0, still_s=0.25)
    m.update(pos(0.0, 0.4, 0.0, vn=1.0), 0.0)
    # One update every 6 ms: it gets there at t = 0.01 and stands still from the next update
    # (t = 0.016); update k has stood still for 0.006 * (k - 1) s.
    verdicts = [m.update(pos(0.01 + 0.006 * k, 0.6, 0.0), 0.0) for k in range(44)]
    assert verdicts[:43] == [None] * 43  # up to k = 42: 0.246 s still, 42 updates in a row
    assert verdicts[43] == "blocked"  # k = 43: 0.252 s


def test_creeping_along_is_not_a_block() -> None:
    """Slow, but more than 1 mm per update: still moving, never blocked."""
    m = MoveMonitor(1.0, 0.0, 0.0, still_s=0.25)
    assert all(m.update(pos(0.05 * k, 0.002 * k, 0.0, vn=0.01), 0.0) is None
               for k in range(100))


def test_standing_still_while_turning_is_not_a_block() -> None:
    m = MoveMonitor(0.0, 0.0, 90.0)
    m.update(pos(0.0, -0.5, 0.0), 10.0)
    assert all(m.update(pos(0.1 * i, -0.5, 0.0), 10.0 + i) is None for i in range(1, 20))
