"""The drone's pose and heading from a MAVLink autopilot, for the receivers beside it.

`rf-world serve --pose-from mavlink:URL` (the emulated receiver beside a real PX4 or ArduPilot
SITL, which publish no Zenoh pose) and `rf-receiver --attitude-from mavlink:URL` (a real
receiver on the vehicle) both read it. It reads the autopilot's LOCAL_POSITION_NED (and the
heading from ATTITUDE) and turns it into the plan frame of docs/DESIGN.md section 2, x = x0 + E,
y = y0 + N, z = -D, heading = yaw in degrees clockwise from north, (x0, y0) being the mission's
`uav.start` (the local NED origin, where the vehicle boots). `t` is the autopilot's
`time_boot_ms` in seconds.

On the link it behaves like a ground-station peripheral: system 255, component 158
(PERIPHERAL), a 1 Hz heartbeat, and SET_MESSAGE_INTERVAL for the two messages (ArduPilot
streams nothing on a new link until asked), repeated until both arrive. It never commands the
vehicle. Link URLs are `sar_common.mav.links` (udpin, udpout, tcp, tcpin); with a signing key
it signs what it sends and ignores the vehicle's frames that fail the check.

A thread of its own owns the socket (the receivers' shells are threaded); `on_pose` and
`on_attitude` are called on it. A reader given no `on_pose` asks for ATTITUDE only. pymavlink's
dialect is used as a codec only (no mavutil): the one module of `sar_common.mav` that imports it.
"""

from __future__ import annotations

import logging
import math
import select
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sar_common.mav.links import LinkUrl
from sar_common.mav.signing import SigningKey, Verifier, timestamp_now
from sar_common.zenoh import Pose

__all__ = ["Attitude", "MavlinkPose", "PoseFromMavlink", "plan_pose"]

SYSID, COMPID = 255, 158
MSG_LOCAL_POSITION_NED, MSG_ATTITUDE = 32, 30
CMD_SET_MESSAGE_INTERVAL = 511
REQUEST_HZ = 20.0
REQUEST_EVERY_S = 2.0
RETRY_S = 1.0


def plan_pose(north_m: float, east_m: float, down_m: float, yaw_rad: float,
              origin_xy: tuple[float, float]) -> tuple[float, float, float, float]:
    """Local NED (m) and yaw (rad) to the plan frame: x, y, z (m), heading (deg from north)."""
    x0, y0 = origin_xy
    return x0 + east_m, y0 + north_m, -down_m, math.degrees(yaw_rad) % 360.0


@dataclass(frozen=True)
class Attitude:
    """The vehicle's heading: `t` on its clock (time_boot_ms, s), degrees clockwise from north."""

    t: float
    heading_deg: float


@dataclass
class PoseFromMavlink:
    """Counters of one MAVLink pose source."""

    poses: int = 0
    attitudes: int = 0
    refused: int = 0
    requests: int = 0
    frames: int = 0


class MavlinkPose:
    """Follows one autopilot on `url`; `start()`, then `stop()`."""

    def __init__(self, url: LinkUrl, *, origin_xy: tuple[float, float] = (0.0, 0.0),
                 on_pose: Callable[[Pose], None] | None = None,
                 on_attitude: Callable[[Attitude], None] | None = None,
                 logger: logging.Logger, signing: SigningKey | None = None) -> None:
        if on_pose is None and on_attitude is None:
            raise ValueError("MavlinkPose needs on_pose, on_attitude or both")
        self.url = url
        self.origin_xy = origin_xy
        self.on_pose = on_pose
        self.on_attitude = on_attitude
        self._wanted = ((MSG_LOCAL_POSITION_NED,) if on_pose is not None else ()) + \
            (MSG_ATTITUDE,)
        self.stats = PoseFromMavlink()
        self._log = logger
        self._mav = mavlink.MAVLink(None, SYSID, COMPID)
        self._parser = mavlink.MAVLink(None)
        self._parser.robust_parsing = True
        self._verifier = Verifier(signing) if signing is not None else None
        if signing is not None:
            self._mav.signing.secret_key = signing.secret
            self._mav.signing.sign_outgoing = True
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._main, name="pose-mavlink", daemon=True)
        self._sock: socket.socket | None = None
        self._listener: socket.socket | None = None
        self._peer: Any = None
        self._yaw: float | None = None
        self._seen: set[str] = set()
        self._seq = 0

    def start(self) -> None:
        self._open()
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(5)
        for s in (self._sock, self._listener):
            if s is not None:
                s.close()

    # -- the socket ------------------------------------------------------------------------
    def _open(self) -> None:
        u = self.url
        if u.transport == "udp":
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            if u.mode == "in":
                s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                s.bind((u.host, u.port))
            else:
                s.bind(("0.0.0.0", 0))
                self._peer = (socket.gethostbyname(u.host), u.port)
            self._sock = s
        elif u.mode == "in":
            ls = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            ls.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            ls.bind((u.host, u.port))
            ls.listen(2)
            self._listener = ls

    def _connect(self) -> None:
        """TCP: (re)connect or accept, without blocking the thread for long."""
        u = self.url
        try:
            if u.mode == "out":
                s = socket.create_connection((u.host, u.port), timeout=RETRY_S)
            elif self._listener is not None and select.select([self._listener], [], [],
                                                               RETRY_S)[0]:
                s, _ = self._listener.accept()
            else:
                return
        except OSError as exc:
            self._log.debug("MAVLink pose %s: %s", u, exc)
            self._stop.wait(RETRY_S)
            return
        s.settimeout(RETRY_S)
        self._sock, self._peer = s, s.getpeername()
        self._log.info("MAVLink pose: connected to %s", self._peer)

    def _send(self, msg: Any) -> None:
        sock, peer = self._sock, self._peer
        if sock is None or peer is None:
            return
        if self._verifier is not None:
            self._mav.signing.timestamp = max(self._mav.signing.timestamp, timestamp_now())
        frame = bytes(msg.pack(self._mav))
        try:
            if self.url.transport == "udp":
                sock.sendto(frame, peer)
            else:
                sock.sendall(frame)
        except OSError as exc:
            self._log.debug("MAVLink pose send: %s", exc)

    # -- the thread ------------------------------------------------------------------------
    def _main(self) -> None:
        next_hb = next_req = 0.0
        while not self._stop.is_set():
            if self._sock is None:
                self._connect()
                continue
            now = time.monotonic()
            if now >= next_hb:
                next_hb = now + 1.0
                self._send(self._mav.heartbeat_encode(
                    mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                    mavlink.MAV_STATE_ACTIVE))
            if now >= next_req and len(self._seen) < len(self._wanted):
                next_req = now + REQUEST_EVERY_S
                self.stats.requests += 1
                for mid in self._wanted:
                    self._send(self._mav.command_long_encode(
                        1, 1, CMD_SET_MESSAGE_INTERVAL, 0, mid, 1e6 / REQUEST_HZ,
                        0, 0, 0, 0, 0))
            if not select.select([self._sock], [], [], 0.2)[0]:
                continue
            try:
                if self.url.transport == "udp":
                    data, addr = self._sock.recvfrom(65535)
                    if self.url.mode == "in":
                        self._peer = addr
                else:
                    data = self._sock.recv(65536)
                    if not data:
                        raise ConnectionResetError("closed")
            except OSError as exc:
                self._log.warning("MAVLink pose %s: %s", self.url, exc)
                if self.url.transport == "tcp":
                    self._sock.close()
                    self._sock = self._peer = None
                continue
            for m in self._parser.parse_buffer(data) or []:
                self._handle(m)

    def waiting_hint(self) -> str:
        """Why no pose has come yet, from what has been heard on the link (any thread)."""
        if self.stats.frames == 0:
            return (f"nothing heard from the autopilot (system 1, component 1) on {self.url}: "
                    "is it sending MAVLink to this address?")
        if self.stats.refused and not self._seen:
            return f"{self.stats.refused} frame(s) failed the signing check: same key?"
        if self.on_pose is not None and "LOCAL_POSITION_NED" not in self._seen:
            return ("the autopilot answers but sends no LOCAL_POSITION_NED yet: ArduCopter "
                    "sends it only once its EKF3 has a position (about 40 s after boot in "
                    "SITL), PX4 once its estimator has a local position")
        if "ATTITUDE" not in self._seen:
            return "the autopilot answers but sends no ATTITUDE yet (requested)"
        return "poses stopped coming"

    def _handle(self, m: Any) -> None:
        if m.get_srcSystem() != 1 or m.get_srcComponent() != 1:
            return
        self.stats.frames += 1
        if self._verifier is not None and self._verifier.check(bytes(m.get_msgbuf())):
            self.stats.refused += 1
            return
        kind = m.get_type()
        if kind == "ATTITUDE":
            self._yaw = float(m.yaw)
            self._seen.add(kind)
            self.stats.attitudes += 1
            if self.on_attitude is not None:
                self.on_attitude(Attitude(t=m.time_boot_ms / 1000.0,
                                          heading_deg=math.degrees(self._yaw) % 360.0))
        elif kind == "LOCAL_POSITION_NED" and self.on_pose is not None:
            self._seen.add(kind)
            if self._yaw is None:
                return
            x, y, z, heading = plan_pose(m.x, m.y, m.z, self._yaw, self.origin_xy)
            self._seq += 1
            self.stats.poses += 1
            self.on_pose(Pose(t=m.time_boot_ms / 1000.0, seq=self._seq, x=x, y=y, z=z,
                              heading_deg=heading))
