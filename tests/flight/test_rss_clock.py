"""The autopilot's clock extrapolated from LOCAL_POSITION_NED (the bound on RSS timestamps)."""

from __future__ import annotations

import time
from dataclasses import dataclass

import pytest

from companion.flight.mavwire import Position
from companion.flight.rss_clock import AutopilotClock


@dataclass
class _Positions:
    """What AutopilotClock reads of a link: its latest position."""

    position: Position | None = None


def _at(mono: float, boot_s: float) -> Position:
    return Position(mono=mono, north_m=0.0, east_m=0.0, down_m=-1.5, vn_mps=0.0, ve_mps=0.0,
                    vd_mps=0.0, boot_s=boot_s)


def test_the_clock_runs_at_the_rate_it_was_seen_to_run() -> None:
    link = _Positions()
    clock = AutopilotClock(link)  # type: ignore[arg-type]
    assert clock.now_s() is None and clock.lag_s() == 0.0
    now = time.monotonic()
    link.position = _at(now - 3.0, 100.0)
    clock.now_s()                         # the first position: the rate's origin
    link.position = _at(now - 1.0, 120.0)  # 20 autopilot s in 2 wall s: 10x
    assert clock.now_s() == pytest.approx(130.0, abs=0.1)
    assert clock.lag_s() == pytest.approx(2.5)
    link.position = _at(now, 5.0)          # a restarted autopilot: its clock starts again
    assert clock.now_s() == pytest.approx(5.0, abs=0.1)
    clock.forget()
    assert clock.now_s() == pytest.approx(5.0, abs=0.1)
