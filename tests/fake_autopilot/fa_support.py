"""Support of the fake_autopilot tests: the missions, a real `fake-autopilot` subprocess, a
small pymavlink client and the MAVSDK subscription helpers. Waiting is always on a message or a
condition under a monotonic deadline.

The autopilot runs as `sys.executable -m fake_autopilot.cli`, so the tests use whatever
environment runs pytest; ports come from `testkit.free_port`.
"""

from __future__ import annotations

import asyncio
import json
import os
import selectors
import struct
import subprocess
import sys
import time
from collections.abc import AsyncIterator, Awaitable, Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from mavsdk.asyncio.plugins.offboard import OffboardError
from pymavlink import mavutil
from testkit import REPO

from sar_common.mav.ids import MASK_POSITION, MASK_POSITION_YAW, MavCmd, ParamType

T = TypeVar("T")

MISSIONS = sorted((REPO / "missions").glob("*.yaml"))
MISSION1 = REPO / "missions" / "floorplan1.yaml"
COMPANION = (1, 191)


# ---- the autopilot process -------------------------------------------------------------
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
        """Terminate it (SIGTERM, a clean stop) and return its stderr."""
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


# ---- a pymavlink client ----------------------------------------------------------------
class Client:
    """pymavlink listening on `udpin:127.0.0.1:PORT` (the autopilot sends to it first)."""

    def __init__(self, port: int, *, source: tuple[int, int] = COMPANION,
                 signing: bytes | None = None) -> None:
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}",
                                               source_system=source[0],
                                               source_component=source[1])
        if signing is not None:   # sign what we send, drop what arrives unsigned
            self.conn.setup_signing(signing, sign_outgoing=True, link_id=0)
        self.seen: list[Any] = []
        self._last_hb_sent = 0.0
        self.stream: Callable[[], None] | None = None
        """Called at 20 Hz while waiting (e.g. to stream offboard setpoints)."""
        self._last_stream = 0.0
        self.send_heartbeats = True
        """False: stop the companion heartbeat (to trigger the heartbeat-loss failsafe)."""

    @property
    def mav(self) -> Any:
        return self.conn.mav

    def close(self) -> None:
        self.conn.close()

    def heartbeat(self) -> None:
        """Our 1 Hz companion heartbeat (ONBOARD_CONTROLLER), sent while we wait."""
        self.mav.heartbeat_send(18, 8, 0, 0, 4)
        self._last_hb_sent = time.monotonic()

    def recv(self, timeout: float = 0.2) -> Any:
        now = time.monotonic()
        if self.send_heartbeats and now - self._last_hb_sent > 1.0:
            self.heartbeat()
        if self.stream is not None and now - self._last_stream >= 0.05:
            self._last_stream = now
            self.stream()
        m = self.conn.recv_match(blocking=True, timeout=min(timeout, 0.05))
        if m is not None and m.get_type() != "BAD_DATA":
            self.seen.append(m)
        return m

    def wait(self, types: str | tuple[str, ...], cond: Callable[[Any], bool] = lambda m: True,
             timeout: float = 5.0, *, already: bool = False) -> Any:
        """The first message of `types` for which `cond` holds; AssertionError on timeout.

        `already`: a message received earlier (while waiting for something else) counts too.
        """
        types = (types,) if isinstance(types, str) else types
        if already:
            for m in self.seen:
                if m.get_type() in types and cond(m):
                    return m
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            m = self.recv(min(0.2, max(0.01, deadline - time.monotonic())))
            if m is not None and m.get_type() in types and cond(m):
                return m
        raise AssertionError(f"no {types} satisfying the condition within {timeout} s")

    def received(self, types: str, cond: Callable[[Any], bool] = lambda m: True) -> bool:
        """Has a message of `types` satisfying `cond` arrived so far (no waiting)?"""
        return any(m.get_type() == types and cond(m) for m in self.seen)

    def connect(self, timeout: float = 5.0) -> Any:
        """Wait for the autopilot's heartbeat (pymavlink then switches to MAVLink 2)."""
        hb = self.wait("HEARTBEAT", lambda m: m.get_srcComponent() == 1, timeout)
        self.heartbeat()
        return hb

    def command(self, command: int, *params: float, timeout: float = 3.0) -> Any:
        """COMMAND_LONG and its COMMAND_ACK."""
        p = list(params) + [0.0] * (7 - len(params))
        self.mav.command_long_send(1, 1, command, 0, *p)
        return self.wait("COMMAND_ACK", lambda m: m.command == command, timeout)

    def set_interval(self, msg_id: int, hz: float) -> None:
        ack = self.command(MavCmd.SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz)
        assert ack.result == 0

    def position_target(self, n: float, e: float, d: float, *, yaw: float | None = None,
                        frame: int = 1) -> None:
        mask = MASK_POSITION if yaw is None else MASK_POSITION_YAW
        self.mav.set_position_target_local_ned_send(0, 1, 1, frame, mask, n, e, d, 0, 0, 0,
                                                    0, 0, 0, yaw or 0.0, 0)

    def param_value(self, name: str, *, bytewise: bool) -> float:
        """A parameter's value, decoding PX4's bytewise integers (PARAM_ENCODE_BYTEWISE)."""
        m = self.param(name)
        if bytewise and m.param_type != ParamType.REAL32:
            return float(struct.unpack("<i", struct.pack("<f", m.param_value))[0])
        return float(m.param_value)

    def param(self, name: str, timeout: float = 3.0) -> Any:
        self.mav.param_request_read_send(1, 1, name.encode(), -1)
        return self.wait("PARAM_VALUE", lambda m: m.param_id == name, timeout)

    def wait_param(self, name: str, cond: Callable[[float], bool], *, bytewise: bool,
                   timeout: float = 5.0) -> float:
        """Read `name` until `cond(value)` holds (a counter reaching a value, say)."""
        deadline = time.monotonic() + timeout
        while True:
            value = self.param_value(name, bytewise=bytewise)
            if cond(value):
                return value
            if time.monotonic() > deadline:
                raise AssertionError(f"{name} = {value:g} after {timeout} s")
            self.recv(0.05)


# ---- MAVSDK ------------------------------------------------------------------------------
async def first(agen: AsyncIterator[T], cond: Callable[[T], bool], timeout: float) -> T:
    """The first item of a MAVSDK subscription that satisfies `cond` (monotonic timeout)."""
    async with asyncio.timeout(timeout):
        async for item in agen:
            if cond(item):
                return item
    raise AssertionError("subscription ended")


async def retry(call: Callable[[], Awaitable[Any]], timeout: float) -> Any:
    """Repeat an offboard call the autopilot may refuse at first, until it is accepted."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            return await call()
        except OffboardError:
            if time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.05)
