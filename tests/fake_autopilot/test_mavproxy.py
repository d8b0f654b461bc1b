"""MAVProxy (from PyPI, non-interactive) connects to the ardupilot personality, reads the mode
and the parameters; a mode change made on a second link shows up in MAVProxy too."""

from __future__ import annotations

import os
import selectors
import socket
import subprocess
import time
from pathlib import Path
from typing import Any

import pytest
from fa_support import MISSION1, Client
from testkit import PY, console_script, free_port

pytestmark = pytest.mark.timeout(60)


def _mavproxy() -> str | None:
    try:
        return console_script("mavproxy.py")
    except FileNotFoundError:
        return None


MAVPROXY = _mavproxy()


class Output:
    """MAVProxy's stdout, read without blocking, searched under a monotonic timeout."""

    def __init__(self, proc: subprocess.Popen[bytes]) -> None:
        assert proc.stdout is not None
        self.proc = proc
        os.set_blocking(proc.stdout.fileno(), False)
        self.sel = selectors.DefaultSelector()
        self.sel.register(proc.stdout, selectors.EVENT_READ)
        self.text = ""

    def wait_for(self, needle: str, timeout: float = 15.0) -> None:
        deadline = time.monotonic() + timeout
        while needle not in self.text:
            if time.monotonic() > deadline:
                raise AssertionError(f"MAVProxy never printed {needle!r}:\n{self.text}")
            if self.sel.select(0.1):
                assert self.proc.stdout is not None
                chunk = self.proc.stdout.read()
                if chunk:
                    self.text += chunk.decode(errors="replace")


@pytest.mark.skipif(MAVPROXY is None, reason="MAVProxy not installed")
def test_mavproxy_reads_mode_and_parameters(autopilot: Any, tmp_path: Path) -> None:
    port, port2 = free_port(socket.SOCK_DGRAM), free_port(socket.SOCK_DGRAM)
    autopilot(MISSION1, "--personality", "ardupilot", "--no-zenoh",
              "--link", f"udpout://127.0.0.1:{port}", "--link", f"udpout://127.0.0.1:{port2}")
    mp = subprocess.Popen(
        [PY, str(MAVPROXY), f"--master=udpin:127.0.0.1:{port}", "--non-interactive",
         "--no-state", "--mav20", "--default-modules=param,mode,cmdlong"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
        cwd=tmp_path, env=dict(os.environ, PYTHONUNBUFFERED="1"), start_new_session=True)
    other = Client(port2)
    try:
        out = Output(mp)
        out.wait_for("Detected vehicle 1:1")
        out.wait_for("Mode STABILIZE")
        other.connect()
        count = other.param("DISARM_DELAY").param_count
        out.wait_for(f"Received {count} parameters")
        out.wait_for("AP: Frame: QUAD/PLUS")
        assert other.command(176, 1, 4).result == 0          # GUIDED, from the other link
        out.wait_for("Mode GUIDED")
    finally:
        other.close()
        mp.terminate()
        try:
            mp.wait(timeout=3)
        except subprocess.TimeoutExpired:
            mp.kill()
            mp.wait()
