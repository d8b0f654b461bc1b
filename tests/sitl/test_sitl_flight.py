"""`companion sil --ardupilot-sitl`: the whole stack against a real ArduCopter SITL, the victim
unknown to the companion, judged on the truth, no wall crossed by the SITL's own path."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pymavlink import mavutil
from sitl_support import START
from testkit import REPO, console_script

from companion.cli import main as companion_main
from companion.flight.flyer import build_searcher
from companion.sil import wall_penetrations
from companion.sil.ardupilot import ArduPilotSitl, SitlBinary
from rf_world.mission import load_mission

pytestmark = pytest.mark.timeout(420)

VICTIM = (9.0, 5.0)
"""In the second room, through the door from the start (3, 5)."""
SPEEDUP = 5
"""The SITL's own --speedup: its physics, EKF and streams run on its simulated clock, which
the assertions below are in; only the wall time shrinks (EKF about 8 s instead of 40 s)."""
SIL = [console_script("companion"), "sil"]


BACKENDS = [
    "pymavlink",
    # MAVSDK on the SITL's TCP port directly (no MAVProxy): the same flight, about a minute
    # more, so CI flies it only with SAR_SITL_ALL_BACKENDS=1.
    pytest.param("mavsdk", marks=pytest.mark.skipif(
        os.environ.get("SAR_SITL_ALL_BACKENDS") != "1",
        reason="set SAR_SITL_ALL_BACKENDS=1 to fly mavsdk against the real SITL too")),
]


# The session's SITL (the wire test's) boots while this flight flies its own.
@pytest.mark.usefixtures("real_sitl")
@pytest.mark.parametrize("backend", BACKENDS)
def test_a_search_against_the_real_sitl_finds_the_victim(
        tmp_path: Path, sitl_path: Path, plan_path: Path, backend: str) -> None:
    out_json = tmp_path / "sil.json"
    # The descent searcher's plan model is built (and cached) here, not in the flight's time.
    build_searcher("descent", plan_path, policy=None)
    # With sil's own broker (no --no-mqtt): without one, companion fly waits 5 s at its end
    # for a broker to take its events.
    res = subprocess.run([*SIL, str(plan_path), "--ardupilot-sitl", str(sitl_path),
                          "--victim", f"{VICTIM[0]:g},{VICTIM[1]:g}", "--searcher", "descent",
                          "--backend", backend, "--sitl-speedup", str(SPEEDUP),
                          "--json", str(out_json),
                          "--out", str(tmp_path / "runs"), "--timeout-s", "240"],
                         capture_output=True, text=True, cwd=REPO, timeout=400)
    log = res.stdout[-4000:] + res.stderr[-3000:]
    assert res.returncode == 0, log
    figures = json.loads(out_json.read_text())
    assert figures["autopilot"] == "ardupilot-sitl" and figures["speed"] == SPEEDUP
    summary, flight = figures["summary"], figures["per_start"][0]
    mission = load_mission(plan_path)
    assert summary["success_rate"] == 1.0 and flight["outcome"] == "found", log
    assert math.dist(flight["estimate_xy"], VICTIM) <= mission.search.found_radius_m
    assert summary["wall_crossings"] == 0 and summary["positions_checked"] > 100, summary
    # The .tlog is the SITL's own record: its LOCAL_POSITION_NED went through the door.
    run_dir = Path(figures["run_dir"])
    log_file = mavutil.mavlink_connection(str(run_dir / "autopilot.tlog"))
    xy = []
    while (m := log_file.recv_match(type="LOCAL_POSITION_NED")) is not None:
        xy.append((START[0] + m.y, START[1] + m.x))
    assert len(xy) >= summary["positions_checked"] * 0.9
    assert max(x for x, _ in xy) > 7.0  # in the second room
    assert wall_penetrations(mission, np.array(xy)) == 0
    assert (run_dir / "companion.log").exists() and (run_dir / "rf-world.log").exists()


def test_a_missing_or_non_executable_binary_is_bad_input(tmp_path: Path,
                                                         plan_path: Path) -> None:
    not_exe = tmp_path / "arducopter"
    not_exe.write_text("#!/bin/sh\n")
    for path, problem in ((tmp_path / "nowhere", "no such file"),
                          (not_exe, "not executable")):
        res = subprocess.run([*SIL, str(plan_path), "--victim", "9,5", "--ardupilot-sitl",
                              str(path), "--out", str(tmp_path / "runs")],
                             capture_output=True, text=True, cwd=REPO, timeout=60)
        assert res.returncode == 2, res.stderr
        assert f"--ardupilot-sitl {path}: {problem}" in res.stderr
    res = subprocess.run([*SIL, str(plan_path), "--victim", "9,5", "--px4-sitl", str(not_exe),
                          "--out", str(tmp_path / "runs")],
                         capture_output=True, text=True, cwd=REPO, timeout=60)
    assert res.returncode == 2 and "--px4-sitl" in res.stderr, res.stderr
    assert not (tmp_path / "runs").exists()  # nothing started, nothing written


def test_a_bad_sitl_speedup_is_bad_input(tmp_path: Path, plan_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    for extra, problem in ((["--sitl-speedup", "5"], "--sitl-speedup needs --ardupilot-sitl"),
                           (["--ardupilot-sitl", sys.executable, "--sitl-defaults",
                             str(plan_path), "--sitl-speedup", "nan"],
                            "--sitl-speedup nan: must be between"),
                           (["--ardupilot-sitl", sys.executable, "--sitl-defaults",
                             str(plan_path), "--sitl-speedup", "0"],
                            "--sitl-speedup 0: must be between")):
        code = companion_main(["sil", str(plan_path), "--victim", "9,5", *extra,
                               "--out", str(tmp_path / "runs")])
        assert code == 2 and problem in capsys.readouterr().err, extra
    assert not (tmp_path / "runs").exists()


def test_the_speedup_reaches_the_sitl_command_line(tmp_path: Path) -> None:
    binary = SitlBinary(path=Path(sys.executable), defaults=tmp_path / "copter.parm")
    for speedup, expected in ((1.0, "1"), (5.0, "5"), (2.5, "2.5")):
        argv = ArduPilotSitl(binary, log_path=tmp_path / "sitl.log", speedup=speedup).argv()
        assert argv[argv.index("--speedup") + 1] == expected
