"""Fault injection (`--fault-*`), on the pure core: each fault does what it says, only that."""

from __future__ import annotations

import math
from typing import Any, Literal

import pytest
from fa_support import MISSIONS

from fake_autopilot.cli import build_parser, config_from_args
from fake_autopilot.config import AutopilotConfig
from fake_autopilot.core import Autopilot
from fake_autopilot.errors import ConfigError
from fake_autopilot.faults import Faults, parse_refusal
from fake_autopilot.protocol import Command
from rf_world.mission import load_mission
from sar_common.mav.ids import MavResult, MsgId

MISSION = load_mission(MISSIONS[0])


def make(personality: Literal["px4", "ardupilot"] = "px4", **faults: Any) -> Autopilot:
    return Autopilot(MISSION, AutopilotConfig(personality=personality, faults=Faults(**faults)))


def cmd(command: int, *params: float) -> Command:
    p = (list(params) + [0.0] * 7)[:7]
    return Command(1, 191, command, tuple(p), 1, 1)  # type: ignore[arg-type]


def acks(ap: Autopilot) -> list[int]:
    out = [m.fields["result"] for _, m in ap.outbox if m.name == "COMMAND_ACK"]
    ap.outbox.clear()
    return out


def run(ap: Autopilot, seconds: float, dt: float = 0.01) -> None:
    for _ in range(int(round(seconds / dt))):
        ap.step(dt, 0.0)


def hovering(**faults: Any) -> Autopilot:
    ap = make("px4", **faults)
    ap.handle(cmd(400, 1), 0, 0.0)
    ap.handle(cmd(22, 0, 0, 0, math.nan, math.nan, math.nan, math.nan), 0, 0.0)
    run(ap, 4)
    return ap


def test_refusals_count_down_then_commands_run() -> None:
    ap = make(refuse=((400, 2),))
    for _ in range(3):
        ap.handle(cmd(400, 1), 0, 0.0)
    assert acks(ap) == [MavResult.DENIED, MavResult.DENIED, MavResult.ACCEPTED]
    assert ap.vehicle.armed
    always = make("ardupilot", refuse=((176, 0),))
    for _ in range(5):
        always.handle(cmd(176, 1, 4), 0, 0.0)
    assert acks(always) == [MavResult.FAILED] * 5


def test_no_auto_disarm_keeps_it_armed_until_told() -> None:
    ap = make("ardupilot", no_auto_disarm=True)
    ap.handle(cmd(400, 1), 0, 0.0)
    run(ap, 30)                            # DISARM_DELAY is 10 s
    assert ap.vehicle.armed
    ap.handle(cmd(400, 0), 0, 0.0)
    assert not ap.vehicle.armed


def test_max_altitude_stalls_the_climb() -> None:
    ap = hovering(max_altitude_m=0.5)
    assert ap.vehicle.kin.altitude_m == pytest.approx(0.5)
    assert ap.vehicle.phase == "takeoff"


def test_stuck_after_a_distance_and_position_lost_after_one() -> None:
    ap = hovering(stuck_after_m=1.0, position_lost_after_m=0.5)
    assert ap.build(MsgId.LOCAL_POSITION_NED) is not None
    ap.vehicle.hold = (4.0, 0.0, -1.5)  # Hold after the take-off: fly there
    run(ap, 10)
    k = ap.vehicle.kin
    assert k.n == pytest.approx(1.0, abs=0.05) and k.vn == 0.0
    assert ap.build(MsgId.LOCAL_POSITION_NED) is None
    ap.handle(cmd(21), 0, 0.0)             # landing still works, straight down
    run(ap, 10)
    assert not ap.vehicle.flying and k.n == pytest.approx(1.0, abs=0.05)


def test_no_fault_by_default() -> None:
    assert not Faults().any
    ap = hovering()
    ap.vehicle.hold = (4.0, 0.0, -1.5)  # Hold after the take-off: fly there
    run(ap, 10)
    assert ap.vehicle.kin.n == pytest.approx(4.0, abs=0.05)


def test_the_command_line() -> None:
    args = build_parser().parse_args([str(MISSIONS[0]), "--fault-refuse", "22",
                                      "--fault-refuse", "21:2", "--fault-stuck-after", "3"])
    faults = config_from_args(args).faults
    assert faults.refuse == ((22, 0), (21, 2)) and faults.stuck_after_m == 3.0
    for bad in ("x", "22:-1", "70000"):
        with pytest.raises(ConfigError, match="--fault-refuse"):
            parse_refusal(bad)
    with pytest.raises(ConfigError, match="--fault-max-altitude"):
        Faults(max_altitude_m=math.nan)
