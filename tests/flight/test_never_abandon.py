"""Every way a flight can fail ends with the vehicle landed and disarmed, on both backends and
both personalities, as the autopilot itself says over MAVLink.

Each failure is provoked by a `--fault-...` option of fake-autopilot (or a searcher that
crashes). The autopilot never disarms by itself (`--fault-no-auto-disarm`) and ignores the
companion's silence (`--companion-loss-action off`), so whatever lands and disarms it is the
companion. A ground station on a link of its own (`VehicleObserver`) reads the HEARTBEAT armed
bit and EXTENDED_SYS_STATE after the companion has exited.
"""

from __future__ import annotations

import asyncio
import os
import socket
import time
from pathlib import Path
from typing import Any

import aiomqtt
import pytest
from flight_support import FP2, FlightStack, VehicleObserver
from testkit import free_port

HERE = Path(__file__).resolve().parent
VICTIM = "38,27"
PAIRS = [(b, p) for p in ("px4", "ardupilot") for b in ("mavsdk", "pymavlink")]


def matrix(fast: int) -> list[object]:
    """All four backend x personality pairs; all but `PAIRS[fast]` marked `matrix` (a flight
    is ~15-30 s of process start-up and flying: the default run covers each path once and,
    across the paths, each pair; `-m matrix` flies the rest of the matrix)."""
    return [pytest.param(b, p, id=f"{b}-{p}", marks=() if i == fast else pytest.mark.matrix)
            for i, (b, p) in enumerate(PAIRS)]


ALONE = ("--fault-no-auto-disarm", "--companion-loss-action", "off")


def oracle_env(**extra: str) -> dict[str, str]:
    return {"PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]),
            "ORACLE_VICTIM": VICTIM, **extra}


def retained_abort(stack: FlightStack) -> None:
    """An `abort` left retained on the broker before the flight (an earlier operator's)."""
    async def go() -> None:
        async with aiomqtt.Client("127.0.0.1", stack.broker.port) as ground:
            await ground.publish(f"sar/{stack.uav}/cmd", b"abort", qos=1, retain=True)
    asyncio.run(go())


def fly_and_observe(tmp: Path, backend: str, personality: str, *, faults: tuple[str, ...],
                    fly_args: tuple[str, ...] = (), env: dict[str, str] | None = None,
                    before_fly: Any = None) -> tuple[FlightStack, dict, VehicleObserver]:
    """Fly the oracle searcher on floorplan2 under `faults`; once companion fly has exited,
    the autopilot's own word on whether it is landed and disarmed."""
    obs_port = free_port(socket.SOCK_DGRAM)
    with VehicleObserver(obs_port) as obs, FlightStack(
            tmp, mission=FP2, policy=None, personality=personality, backend=backend,
            speed=20, ap_args=("--link", f"udpin://127.0.0.1:{obs_port}", *ALONE, *faults),
            fly_args=("--searcher", "oracle_searcher:make", *fly_args),
            fly_env=oracle_env(**(env or {})), before_fly=before_fly) as stack:
        code, summary = stack.result(120)
        obs.exited_mono = time.monotonic()
        obs.wait_fresh(obs.exited_mono)
        assert code == 1, stack.fly.text()[-3000:]
    return stack, summary, obs


def link_error_steps(stack: FlightStack) -> list[str]:
    return [r["step"] for r in stack.records("event", event="failsafe", reason="link_error")]


def assert_secured(stack: FlightStack, summary: dict, obs: VehicleObserver) -> None:
    assert obs.landed_and_disarmed, (obs.armed, obs.landed_state, obs.altitude_m,
                                     stack.fly.text()[-3000:])
    if obs.altitude_mono > obs.exited_mono:  # the position, where it still streams
        assert obs.altitude_m is not None and obs.altitude_m < 0.1
    assert summary["vehicle_secured"] is True


@pytest.mark.parametrize(("backend", "personality"), matrix(0))
def test_search_failure_lands_and_disarms_through_refusals(tmp_path: Path, backend: str,
                                                           personality: str) -> None:
    """The step budget spent: the search lands; the first two NAV_LANDs are refused, and
    retried. A retained `abort` on the broker from before the flight is not obeyed."""
    stack, summary, obs = fly_and_observe(
        tmp_path, backend, personality,
        faults=("--fault-refuse", "21:2"), fly_args=("--max-steps", "2"),
        before_fly=retained_abort)
    assert summary["outcome"] == "not_found" and summary["steps"] == 2
    assert summary["commands_ignored"] == {"retained": 1}
    assert "ended_armed" not in summary["failsafes"]
    assert_secured(stack, summary, obs)


@pytest.mark.parametrize(("backend", "personality"), matrix(1))
def test_no_arrival_lands_and_disarms(tmp_path: Path, backend: str, personality: str) -> None:
    """The position estimate stops half-way through a move (heartbeats go on): no arrival
    within --move-timeout-s, a link error with the link up; the companion lands on the
    autopilot's landed state and disarms."""
    stack, summary, obs = fly_and_observe(
        tmp_path, backend, personality, faults=("--fault-position-lost-after", "0.5"),
        fly_args=("--move-timeout-s", "2"))
    assert summary["outcome"] == "failed" and "ended_armed" in summary["failsafes"]
    assert link_error_steps(stack) in (["step"], ["recentre"])
    assert_secured(stack, summary, obs)


@pytest.mark.parametrize(("backend", "personality"), matrix(2))
def test_stuck_after_a_block_lands_and_disarms(tmp_path: Path, backend: str,
                                               personality: str) -> None:
    """The vehicle stops answering its setpoints half-way through a move: the move is blocked,
    the way back too ("could not return to the cell after a wall block")."""
    stack, summary, obs = fly_and_observe(tmp_path, backend, personality,
                                          faults=("--fault-stuck-after", "0.5"))
    assert summary["outcome"] == "failed" and "ended_armed" in summary["failsafes"]
    assert link_error_steps(stack) == ["search"]
    assert_secured(stack, summary, obs)


@pytest.mark.parametrize(("backend", "personality"), matrix(3))
def test_climb_timeout_lands_and_disarms(tmp_path: Path, backend: str,
                                         personality: str) -> None:
    """Armed and climbing, the vehicle stalls at 0.5 m: the climb times out."""
    stack, summary, obs = fly_and_observe(tmp_path, backend, personality,
                                          faults=("--fault-max-altitude", "0.5"),
                                          fly_args=("--prepare-timeout-s", "3"))
    assert summary["outcome"] == "failed" and "ended_armed" in summary["failsafes"]
    assert link_error_steps(stack) == ["takeoff"]
    assert_secured(stack, summary, obs)


@pytest.mark.parametrize(("backend", "personality"), matrix(0))
def test_refused_takeoff_disarms(tmp_path: Path, backend: str, personality: str) -> None:
    """Armed, then NAV_TAKEOFF refused every time: armed on the ground, disarmed."""
    stack, summary, obs = fly_and_observe(tmp_path, backend, personality,
                                          faults=("--fault-refuse", "22"))
    assert summary["outcome"] == "failed" and "ended_armed" in summary["failsafes"]
    assert link_error_steps(stack) == ["takeoff"]
    assert any(r.get("kind") == "disarm" for r in stack.flight_log())
    assert_secured(stack, summary, obs)


@pytest.mark.parametrize(("backend", "personality"), matrix(1))
def test_internal_error_lands_and_disarms(tmp_path: Path, backend: str,
                                          personality: str) -> None:
    """The searcher raises at its third decision (the flight's reset forgets the two warm-up
    decisions): an internal error after two steps, landed and disarmed."""
    stack, summary, obs = fly_and_observe(tmp_path, backend, personality, faults=(),
                                          env={"ORACLE_CRASH_AT": "3"})
    assert summary["outcome"] == "failed" and "ended_armed" in summary["failsafes"]
    assert [r["event"] for r in stack.records("event", reason="internal_error")] == ["failsafe"]
    assert summary["steps"] == 2
    assert_secured(stack, summary, obs)


@pytest.mark.parametrize(("backend", "personality"), matrix(2))
def test_a_landing_always_refused_lands_by_the_mode(tmp_path: Path, backend: str,
                                                    personality: str) -> None:
    """The step budget spent, and NAV_LAND refused every time: the vehicle is put in its LAND
    mode (DO_SET_MODE) instead, and disarmed once down."""
    stack, summary, obs = fly_and_observe(tmp_path, backend, personality,
                                          faults=("--fault-refuse", "21"),
                                          fly_args=("--max-steps", "2"))
    assert summary["outcome"] == "failed" and "ended_armed" in summary["failsafes"]
    assert link_error_steps(stack) == ["land"]
    assert [r["by_mode"] for r in stack.records("land") if "by_mode" in r] == [True]
    assert_secured(stack, summary, obs)


# -- someone else flies the vehicle ---------------------------------------------------------------

HOLD = {"px4": (1, 4, 3), "ardupilot": (1, 5)}  # DO_SET_MODE: PX4 AUTO/LOITER, Copter LOITER


def intervene(tmp: Path, backend: str, personality: str, *params: float
              ) -> tuple[FlightStack, dict, VehicleObserver]:
    """After two steps a ground station sends COMMAND_LONG `params` (command first)."""
    obs_port = free_port(socket.SOCK_DGRAM)
    with VehicleObserver(obs_port) as obs, FlightStack(
            tmp, mission=FP2, policy=None, personality=personality, backend=backend,
            speed=20, ap_args=("--link", f"udpin://127.0.0.1:{obs_port}", *ALONE),
            fly_args=("--searcher", "oracle_searcher:make"), fly_env=oracle_env()) as stack:
        stack.wait_steps(2)
        obs.command(*params)
        code, summary = stack.result(120)
        obs.exited_mono = time.monotonic()
        obs.wait_fresh(obs.exited_mono)
        assert code == 1, stack.fly.text()[-3000:]
    return stack, summary, obs


@pytest.mark.parametrize(("backend", "personality"), [
    ("mavsdk", "px4"), pytest.param("pymavlink", "ardupilot", marks=pytest.mark.matrix)])
def test_a_mode_change_by_someone_else_is_named_and_lands(tmp_path: Path, backend: str,
                                                          personality: str) -> None:
    stack, summary, obs = intervene(tmp_path, backend, personality, 176, *HOLD[personality])
    assert summary["outcome"] == "aborted" and summary["failsafes"][0] == "mode_changed"
    assert [r["reason"] for r in stack.records("event", event="failsafe")][0] == "mode_changed"
    assert summary["wall_blocks"] == 0 and not stack.records("event", event="wall_blocked")
    assert_secured(stack, summary, obs)


@pytest.mark.parametrize(("backend", "personality"), [
    ("pymavlink", "px4"), pytest.param("mavsdk", "ardupilot", marks=pytest.mark.matrix)])
def test_a_disarm_by_someone_else_is_named(tmp_path: Path, backend: str,
                                           personality: str) -> None:
    stack, summary, obs = intervene(tmp_path, backend, personality, 400, 0, 21196)
    assert summary["outcome"] == "aborted" and summary["failsafes"] == ["disarmed_by_other"]
    assert summary["wall_blocks"] == 0 and not stack.records("event", event="wall_blocked")
    assert_secured(stack, summary, obs)
