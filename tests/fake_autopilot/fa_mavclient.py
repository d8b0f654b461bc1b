"""A small pymavlink client for the tests: waits on messages under a monotonic timeout."""

from __future__ import annotations

import struct
import time
from collections.abc import Callable
from typing import Any

from pymavlink import mavutil

COMPANION = (1, 191)


class Client:
    """pymavlink listening on `udpin:127.0.0.1:PORT` (the autopilot sends to it first)."""

    def __init__(self, port: int, *, source: tuple[int, int] = COMPANION) -> None:
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}",
                                               source_system=source[0],
                                               source_component=source[1])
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
        ack = self.command(511, msg_id, 1e6 / hz)
        assert ack.result == 0

    def position_target(self, n: float, e: float, d: float, *, yaw: float | None = None,
                        frame: int = 1) -> None:
        mask = 3576 if yaw is None else 2552
        self.mav.set_position_target_local_ned_send(0, 1, 1, frame, mask, n, e, d, 0, 0, 0,
                                                    0, 0, 0, yaw or 0.0, 0)

    def param_value(self, name: str, *, bytewise: bool) -> float:
        """A parameter's value, decoding PX4's bytewise integers (PARAM_ENCODE_BYTEWISE)."""
        m = self.param(name)
        if bytewise and m.param_type != 9:
            return float(struct.unpack("<i", struct.pack("<f", m.param_value))[0])
        return float(m.param_value)

    def param(self, name: str, timeout: float = 3.0) -> Any:
        self.mav.param_request_read_send(1, 1, name.encode(), -1)
        return self.wait("PARAM_VALUE", lambda m: m.param_id == name, timeout)
