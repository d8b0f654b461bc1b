"""Verbose logging is for the project's own loggers: libraries stay at INFO (sar_common.logs)."""

from __future__ import annotations

import subprocess
import sys

from testkit import REPO

EMIT = """
import logging, sys
from sar_common.logs import configure_logging, parse_level
configure_logging("proc", parse_level(sys.argv[1]))
for name in ("companion.fly", "rf_world.serve", "fake_autopilot", "sar_common.zenoh",
             "matplotlib.font_manager", "asyncio", "companionship"):
    logging.getLogger(name).debug("debug from %s", name)
    logging.getLogger(name).info("info from %s", name)
"""


def emitted(level: str) -> list[str]:
    out = subprocess.run([sys.executable, "-c", EMIT, level], capture_output=True, text=True,
                         timeout=30, cwd=REPO, check=True)
    return [line.split(" ", 2)[2] for line in out.stderr.splitlines()]


def test_debug_is_ours_only() -> None:
    lines = emitted("DEBUG")
    ours = ("companion.fly", "rf_world.serve", "fake_autopilot", "sar_common.zenoh")
    assert [f"proc DEBUG debug from {n}" for n in ours] == [
        line for line in lines if "DEBUG" in line]
    # Every logger still says what it says at INFO, ours and the libraries'.
    assert sum("INFO info from" in line for line in lines) == 7


def test_info_and_warning_levels() -> None:
    assert not any("DEBUG" in line for line in emitted("info"))
    assert emitted("WARNING") == []


def test_a_bad_level_is_exit_2() -> None:
    out = subprocess.run([sys.executable, "-m", "rf_world.cli", "serve", "nowhere.yaml",
                          "--log-level", "loud"], capture_output=True, text=True, timeout=60,
                         cwd=REPO)
    assert out.returncode == 2, out.stdout + out.stderr
    assert "--log-level" in out.stdout and "'loud'" in out.stdout
    assert "Traceback" not in out.stdout + out.stderr
