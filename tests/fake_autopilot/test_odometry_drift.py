"""`fake-autopilot --odometry-drift`: LOCAL_POSITION_NED and ATTITUDE from a drifting estimate,
setpoints flown in its frame, walls and the Zenoh pose on the truth."""

from __future__ import annotations

import math
from typing import Any

import pytest
from fa_support import MISSIONS

from fake_autopilot.config import AutopilotConfig
from fake_autopilot.core import Autopilot
from fake_autopilot.errors import ConfigError
from fake_autopilot.personality import Behaviour
from fake_autopilot.protocol import Command, PositionTarget
from rf_world.geometry import FloorPlanGeometry
from rf_world.mission import load_mission
from sar_common.mav.ids import MsgId

MISSION = load_mission(MISSIONS[0])


def _cmd(command: int, *params: float) -> Command:
    p = (list(params) + [0.0] * 7)[:7]
    return Command(1, 191, command, tuple(p), 1, 1)  # type: ignore[arg-type]


def _sp(n: float, e: float, d: float) -> PositionTarget:
    return PositionTarget(1, 191, 1, 1, 1, 3576, n, e, d, 0, 0, 0, 0, 0)


def _fly_north(metres: float, **cfg: Any) -> tuple[Autopilot, dict[str, float]]:
    """PX4, take off, then OFFBOARD to `metres` north of the take-off point; LOCAL_POSITION_NED
    at the end."""
    ap = Autopilot(MISSION, AutopilotConfig(personality="px4", **cfg))
    ap.handle(_cmd(400, 1), 0, 0.0)
    ap.handle(_cmd(22, 0, 0, 0, math.nan, math.nan, math.nan, math.nan), 0, 0.0)
    wall = 0.0
    for _ in range(500):
        wall += 0.01
        ap.step(0.01, wall)
    ap.handle(_sp(metres, 0, -1.5), 0, wall)
    ap.handle(_cmd(176, 129, 6), 0, wall)
    assert ap.vehicle.behaviour == Behaviour.POSITION
    for i in range(int(metres / MISSION.uav.speed_mps * 100) + 1500):
        wall += 0.01
        if i % 20 == 0:
            ap.handle(_sp(metres, 0, -1.5), 0, wall)
        ap.step(0.01, wall)
    msg = ap.build(MsgId.LOCAL_POSITION_NED)
    assert msg is not None
    return ap, msg.fields


def test_the_estimate_reaches_the_setpoint_and_the_truth_is_off_by_the_drift() -> None:
    x0, y0 = MISSION.uav.start
    metres = 20.0
    assert FloorPlanGeometry(MISSION.floorplan).travel(
        (x0, y0), (x0, y0 + metres), MISSION.uav.radius_m) == pytest.approx(metres)
    ap, est = _fly_north(metres, odometry_drift_pct=5.0, odometry_seed=3)
    k = ap.vehicle.kin
    odo = ap.vehicle.odometry
    # What the companion reads: at the setpoint.
    assert est["x"] == pytest.approx(metres, abs=0.05) and est["y"] == pytest.approx(0, abs=0.05)
    # The truth (and the Zenoh pose, which is the truth) is off by the drift: more than nothing,
    # at most 5 % of the distance flown.
    off = math.hypot(k.n - est["x"], k.e - est["y"])
    assert 0.05 < off <= 0.05 * odo.flown_m + 0.05
    x, y, _z, _h = ap.plan_pose()
    assert (x, y) == pytest.approx((x0 + k.e, y0 + k.n))
    # Without drift the estimate is the truth, exactly.
    ap0, est0 = _fly_north(metres)
    assert (est0["x"], est0["y"]) == (ap0.vehicle.kin.n, ap0.vehicle.kin.e)


def test_the_yaw_estimate_drifts_at_its_rate() -> None:
    ap, _est = _fly_north(5.0, yaw_drift_deg_per_min=10.0)
    att = ap.build(MsgId.ATTITUDE)
    assert att is not None
    err = math.remainder(att.fields["yaw"] - ap.vehicle.kin.yaw, 2 * math.pi)
    assert err == pytest.approx(math.radians(10.0 * ap.sim_t / 60.0), abs=1e-6)
    assert err > 0


@pytest.mark.parametrize(("flag", "value"), [("odometry_drift_pct", -1.0),
                                             ("odometry_drift_pct", math.nan),
                                             ("yaw_drift_deg_per_min", math.inf)])
def test_bad_drift_flags_are_refused(flag: str, value: float) -> None:
    with pytest.raises(ConfigError):
        AutopilotConfig(**{flag: value})  # type: ignore[arg-type]


def test_the_cli_refuses_a_bad_drift_naming_the_flag() -> None:
    import subprocess

    from testkit import console_script

    done = subprocess.run([console_script("fake-autopilot"), str(MISSIONS[0]),
                           "--odometry-drift", "200", "--tlog", "none"],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "--odometry-drift" in done.stderr
