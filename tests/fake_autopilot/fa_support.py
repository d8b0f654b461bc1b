"""Test support: launch a real `fake-autopilot` subprocess, on ports nobody else uses."""

from __future__ import annotations

import json
import os
import selectors
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[2]
MISSIONS = sorted((REPO / "missions").glob("*.yaml"))
MISSION1 = REPO / "missions" / "floorplan1.yaml"


def free_udp_port() -> int:
    """A UDP port free right now on 127.0.0.1 (the OS picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class Running:
    proc: subprocess.Popen[str]
    info: dict[str, Any]
    tlog: Path

    @property
    def port(self) -> int:
        """Local port of the first link (for udpin links)."""
        return int(self.info["local_ports"][0])

    def stop(self) -> str:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        assert self.proc.stderr is not None
        return self.proc.stderr.read()


def start_autopilot(mission: Path, *args: str, tlog: Path, timeout_s: float = 15.0
                    ) -> Running:
    """Launch the CLI and wait (monotonic timeout) for its ready line."""
    cmd = [sys.executable, "-m", "fake_autopilot.cli", str(mission), "--tlog", str(tlog), *args]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=REPO, env=env)
    assert proc.stdout is not None
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"fake-autopilot exited {proc.returncode}: "
                               f"{proc.stderr.read() if proc.stderr else ''}")
        if sel.select(timeout=0.1):
            line = proc.stdout.readline()
            if line.startswith("fake-autopilot ready "):
                sel.close()
                return Running(proc, json.loads(line.split(" ", 2)[2]), tlog)
    proc.kill()
    raise TimeoutError("fake-autopilot did not get ready")
