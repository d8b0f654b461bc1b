"""Builders shared by the rf_world tests: small missions, the paper plans' paths, a child
process."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
from pathlib import Path
from typing import Any

from testkit import REPO

from rf_world.mission import Mission, parse_mission

MISSIONS = REPO / "missions"
PAPER_PLANS = ("floorplan1", "floorplan2")


def small_mission(**sections: Any) -> Mission:
    """A 20 m x 16 m empty room, omni antennas, no reflections; sections override (tuples!)."""
    base: dict[str, Any] = {
        "name": "test-room",
        "floorplan": {"size_m": (20.0, 16.0), "wall_height_m": 3.0},
        "victim": {"position": (14.0, 11.0), "height_m": 1.0, "tx_power_dbm": 25.0,
                   "frequency_hz": 2.4e9, "antenna": {"pattern": "omni"}},
        "uav": {"start": (3.0, 3.0), "altitude_m": 1.5,
                "receiver": {"antenna": {"pattern": "omni"}}},
        "radio": {"reflections": 0},
    }
    mission = parse_mission(base, source="<test>")
    return mission.with_changes(**sections) if sections else mission


class Process:
    """A child process in its own process group, its output kept in a file; `stop()` ends it."""

    def __init__(self, args: list[str], log: Path) -> None:
        self.args = args
        self.log_path = log
        self._log = open(log, "wb")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(args, stdout=self._log, stderr=subprocess.STDOUT,
                                     cwd=REPO, start_new_session=True,
                                     env={**os.environ, "PYTHONUNBUFFERED": "1"})

    def text(self) -> str:
        return self.log_path.read_text(errors="replace")

    def stop(self) -> None:
        if self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        self._log.close()
