"""`companion sil --world-engine sionna`: a policy trained on our fast engine flies against
Sionna RT's world (model mismatch, as a real flight has it) on floorplan2, and finds the victim.

Skipped when the `sionna` extra is not usable. The Sionna map (default settings, the ones
`rf-world serve --engine sionna` asks for) is computed first into the test's cache, so that
the receiver starts within the stack's start-up wait.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
from pathlib import Path

import pytest
from flight_support import FP2
from testkit import REPO, console_script

from rf_world.engines import sionna_available
from rf_world.mission import load_mission

pytestmark = pytest.mark.skipif(not sionna_available(),
                                reason="the sionna extra (Sionna RT + libLLVM) is not installed")

SIL = [console_script("companion"), "sil"]


def test_sil_flies_a_fast_engine_policy_in_sionnas_world(tmp_path: Path,
                                                         policies: dict[str, Path]) -> None:
    from rf_world.engines.sionna_engine import SionnaSettings, raw_cache_path, result_for

    cache = tmp_path / "maps"
    mission = load_mission(FP2)
    result_for(mission, SionnaSettings(), cache)
    assert raw_cache_path(mission, SionnaSettings(), cache).is_file()
    uav = f"sion{os.getpid()}"
    # With sil's own broker (no --no-mqtt): without one, companion fly waits 5 s at its end
    # for a broker to take its events.
    res = subprocess.run([*SIL, str(FP2), "--policy", str(policies["floorplan2"]),
                          "--world-engine", "sionna", "--speed", "20", "--json",
                          str(tmp_path / "sil.json"), "--out", str(tmp_path / "runs"),
                          "--uav", uav],
                         capture_output=True, text=True, cwd=REPO, timeout=300,
                         env={**os.environ, "SAR_CACHE_DIR": str(cache)})
    figures = json.loads((tmp_path / "sil.json").read_text())
    log = (Path(figures["run_dir"]) / "rf-world.log").read_text()
    assert "engine sionna" in log, log[-2000:]
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    assert re.search(r"wall penetrations +0 ", res.stdout), res.stdout
    assert figures["summary"]["success_rate"] == 1.0
    start = figures["per_start"][0]
    assert start["estimate_error_m"] <= mission.search.found_radius_m
