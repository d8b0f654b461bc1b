"""The MAVLink wire, shared by both link backends: the socket, decoding, vehicle state, .tlog.

This is the one module that touches pymavlink (its MAVLink 2 codec, used as a library: no
`mavutil`, no environment switches, no module globals). It owns the link's socket (UDP or TCP,
`wire_socket`; with MAVLink 2 signing when given a key) to the autopilot
and turns the few messages the flight needs into typed values (`VehicleState`). Both backends
read the vehicle from here: the pymavlink backend also sends through `Wire.send_msg`; the
MAVSDK backend runs MAVSDK on a `raw://` connection whose bytes go through `Wire.send_raw`
(called on MAVSDK's own thread) and whose input is fed from this socket.

Everything sent and received is written to a MAVLink telemetry log (`sar_common.mav.tlog`, as
MAVProxy and QGroundControl write it), readable with `mavlogdump.py`. Link URLs are
`sar_common.mav.links.LinkUrl`, the same forms the autopilot reads.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import threading
import time
from collections import OrderedDict, deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.flight.battery import BatteryReading, battery_status_reading, sys_status_reading
from companion.flight.telemetry_gate import PositionFix, TelemetryGate
from companion.flight.wire_socket import LinkSocket
from sar_common.mav.ids import MavAutopilot, MsgId
from sar_common.mav.links import LinkUrl
from sar_common.mav.signing import Refusal, SigningKey, Verifier, timestamp_now
from sar_common.mav.tlog import TlogWriter
from sar_common.mav.wire import frame_msg_id

__all__ = [
    "AUTOPILOT_ARDUPILOT",
    "AUTOPILOT_PX4",
    "LinkUrl",
    "Position",
    "SetpointSent",
    "StatusText",
    "VehicleState",
    "Wire",
    "mavlink",
]

AUTOPILOT_PX4 = MavAutopilot.PX4
AUTOPILOT_ARDUPILOT = MavAutopilot.ARDUPILOTMEGA
_IGNORED_TYPES = {mavlink.MAV_TYPE_GCS, mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
                  mavlink.MAV_TYPE_GIMBAL, mavlink.MAV_TYPE_ADSB}
_SETPOINT_ID = MsgId.SET_POSITION_TARGET_LOCAL_NED
_PEER_SILENT_S = 2.0
"""The vehicle's sender silent this long (wall s): a new sender claiming to be it is followed."""
_MAX_PARSERS = 16
"""Decoders kept, one per sender, the least recently heard dropped first."""


@dataclass(frozen=True)
class Position:
    """LOCAL_POSITION_NED: metres and m/s from the take-off point; `mono` when it arrived,
    `boot_s` the autopilot's own clock (time_boot_ms / 1000)."""

    mono: float
    north_m: float
    east_m: float
    down_m: float
    vn_mps: float
    ve_mps: float
    vd_mps: float
    boot_s: float = math.nan

    @property
    def speed_mps(self) -> float:
        return math.hypot(self.vn_mps, self.ve_mps, self.vd_mps)


@dataclass(frozen=True)
class StatusText:
    mono: float
    severity: int
    text: str


@dataclass(frozen=True)
class SetpointSent:
    """A SET_POSITION_TARGET_LOCAL_NED as it left the socket (`mono` = sendto time)."""

    mono: float
    north_m: float
    east_m: float
    down_m: float
    yaw_rad: float


@dataclass
class VehicleState:
    """What the autopilot (sysid 1, compid 1) last said about itself."""

    heartbeat_mono: float | None = None
    autopilot: int | None = None
    armed: bool = False
    custom_mode: int | None = None
    system_status: int | None = None
    position: Position | None = None
    yaw_deg: float | None = None
    landed_state: int | None = None  # MAV_LANDED_STATE: 1 on ground, 2 in air, 3/4 up/down
    sensors_health: int | None = None
    sensors_present: int | None = None
    home_seen: bool = False
    battery: BatteryReading | None = None
    """The last battery report believed (BATTERY_STATUS id 0 once one has come, else
    SYS_STATUS): `companion.flight.battery`."""
    battery_status_seen: bool = False

    @property
    def personality(self) -> Literal["px4", "ardupilot", "unknown"]:
        if self.autopilot == AUTOPILOT_PX4:
            return "px4"
        if self.autopilot == AUTOPILOT_ARDUPILOT:
            return "ardupilot"
        return "unknown"

    def heartbeat_age_s(self, now: float | None = None) -> float:
        if self.heartbeat_mono is None:
            return math.inf
        return (time.monotonic() if now is None else now) - self.heartbeat_mono


class Wire:
    """The link to the autopilot, on the running event loop.

    `on_message(msg)` callbacks run on the loop for every decoded message from the vehicle;
    `on_raw(datagram)` (MAVSDK's input) too. `hold_setpoints` drops outgoing position setpoints
    while the link is considered lost, whoever produced them.

    With `signing`, every frame `send_msg` sends is signed (MAVLink 2 signing, link id 0) and
    every received frame that is unsigned, wrongly signed or replayed is dropped before anything
    reads it, counted in `refused` by reason (`Refusal`).
    """

    def __init__(self, url: LinkUrl, *, logger: logging.Logger, tlog: Path | None = None,
                 source_system: int = 1, source_component: int = 191,
                 signing: SigningKey | None = None) -> None:
        self.url = url
        self.state = VehicleState()
        self.statustexts: deque[StatusText] = deque(maxlen=200)
        self.hold_setpoints = False
        self.on_message: list[Callable[[Any], None]] = []
        self.on_raw: Callable[[bytes], None] | None = None
        self.on_setpoint: Callable[[SetpointSent], None] | None = None
        self._log = logger
        self._tlog = TlogWriter(tlog) if tlog is not None else None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._loop_thread: int | None = None
        self._socket = LinkSocket(url, logger=logger)
        self._parsers: OrderedDict[Any, Any] = OrderedDict()
        self._vehicle_peer: Any = None
        self._vehicle_peer_mono = 0.0
        self.bad_datagrams = 0
        """Datagrams (or stream chunks) the decoder choked on, dropped."""
        self._out_parser = mavlink.MAVLink(None)
        self._out_parser.robust_parsing = True
        self._out_lock = threading.Lock()
        self.mav = mavlink.MAVLink(self, srcSystem=source_system, srcComponent=source_component)
        self.mav.robust_parsing = True
        self._verifier = Verifier(signing) if signing is not None else None
        self.refused: dict[str, int] = {r.value: 0 for r in Refusal} if signing else {}
        if signing is not None:
            self.mav.signing.secret_key = signing.secret
            self.mav.signing.sign_outgoing = True
        self._waiters: list[tuple[Callable[[], bool], asyncio.Future[None]]] = []
        self.gate = TelemetryGate()
        """What of the vehicle's telemetry is believed; `gate.refused` counts the rest."""
        self.sent = 0
        self.dropped_setpoints = 0

    # -- lifecycle -----------------------------------------------------------------------------

    def open(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._loop_thread = threading.get_ident()
        self._socket.open(self._loop, self._received)

    def close(self) -> None:
        self._socket.close()
        for _, fut in self._waiters:
            if not fut.done():
                fut.cancel()
        self._waiters.clear()
        if self._tlog is not None:
            self._tlog.close()

    @property
    def tlog_path(self) -> Path | None:
        return None if self._tlog is None else self._tlog.path

    # -- receiving (the loop) ------------------------------------------------------------------

    def _parser_for(self, peer: Any) -> Any:
        """One decoder per sender: a partial frame at the end of someone else's datagram can
        never swallow the start of the vehicle's next one."""
        parser = self._parsers.get(peer)
        if parser is None:
            parser = mavlink.MAVLink(None)
            parser.robust_parsing = True
            self._parsers[peer] = parser
            if len(self._parsers) > _MAX_PARSERS:
                self._parsers.popitem(last=False)
        else:
            self._parsers.move_to_end(peer)
        return parser

    def _received(self, data: bytes, addr: Any) -> None:
        """A datagram (or a chunk of a TCP stream) from the link, on the loop; whatever it
        holds, it never raises."""
        try:
            self._received_checked(data, addr)
        except Exception:  # noqa: BLE001 - input from the wire must never end the flight
            self.bad_datagrams += 1
            if self.bad_datagrams == 1 or self.bad_datagrams % 1000 == 0:
                self._log.warning("MAVLink: %d undecodable datagram(s) dropped",
                                  self.bad_datagrams, exc_info=self.bad_datagrams == 1)

    def _received_checked(self, data: bytes, addr: Any) -> None:
        msgs = self._parser_for(addr).parse_buffer(data) or []
        verifier = self._verifier
        if verifier is not None:
            msgs = [m for m in msgs if self._signed_ok(verifier, m)]
        # A udpin link answers the vehicle: whoever sent a frame as it (1/1), and with
        # signing only a frame that passed; anyone else cannot divert our setpoints. Another
        # sender claiming to be it is followed only once the one followed has been silent for
        # `_PEER_SILENT_S` (the vehicle restarted on a new port).
        if any(m.get_srcSystem() == 1 and m.get_srcComponent() == 1 for m in msgs):
            now = time.monotonic()
            if self.url.transport != "udp" or addr == self._vehicle_peer or \
                    self._vehicle_peer is None or now - self._vehicle_peer_mono > _PEER_SILENT_S:
                self._vehicle_peer, self._vehicle_peer_mono = addr, now
                self._socket.follow(addr)
            else:
                self.gate.refused["vehicle_from_another_sender"] += 1
                if self._waiters:
                    self._check_waiters()
                return
        if self.on_raw is not None and (verifier is None or msgs):
            self.on_raw(data)
        for msg in msgs:
            if self._tlog is not None:
                self._tlog.write(bytes(msg.get_msgbuf()))
            self._handle(msg)
        if msgs and self._waiters:
            self._check_waiters()

    def _signed_ok(self, verifier: Verifier, msg: Any) -> bool:
        refusal = verifier.check(bytes(msg.get_msgbuf()))
        if refusal is None:
            return True
        self.refused[refusal.value] += 1
        return False

    def _handle(self, msg: Any) -> None:
        if msg.get_srcSystem() != 1 or msg.get_srcComponent() != 1:
            return
        now = time.monotonic()
        st = self.state
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            if msg.type in _IGNORED_TYPES or msg.autopilot == mavlink.MAV_AUTOPILOT_INVALID:
                return
            if not self.gate.autopilot(msg.autopilot):
                return
            st.heartbeat_mono = now
            st.autopilot = msg.autopilot
            st.armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
            st.custom_mode = msg.custom_mode
            st.system_status = msg.system_status
        elif kind == "LOCAL_POSITION_NED":
            fix = PositionFix(msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz,
                              msg.time_boot_ms / 1000.0)
            if not self.gate.position(fix):
                return
            st.position = Position(now, fix.north_m, fix.east_m, fix.down_m, fix.vn_mps,
                                   fix.ve_mps, fix.vd_mps, fix.boot_s)
        elif kind == "ATTITUDE":
            if not self.gate.yaw(msg.yaw):
                return
            st.yaw_deg = math.degrees(msg.yaw) % 360.0
        elif kind == "EXTENDED_SYS_STATE":
            st.landed_state = msg.landed_state
        elif kind == "SYS_STATUS":
            st.sensors_health = msg.onboard_control_sensors_health
            st.sensors_present = msg.onboard_control_sensors_present
            if not st.battery_status_seen:
                self._battery(*sys_status_reading(msg.battery_remaining, msg.voltage_battery,
                                                  msg.current_battery, self._boot_s()))
        elif kind == "BATTERY_STATUS":
            if msg.id == 0:  # the first battery; another pack is not the one flown on
                st.battery_status_seen = True
                self._battery(*battery_status_reading(
                    msg.battery_remaining, list(msg.voltages), msg.current_battery,
                    getattr(msg, "time_remaining", 0), self._boot_s()))
        elif kind == "HOME_POSITION":
            st.home_seen = True
        elif kind == "STATUSTEXT":
            text = msg.text if isinstance(msg.text, str) else bytes(msg.text).decode(
                errors="replace")
            self.statustexts.append(StatusText(now, msg.severity, text.rstrip("\x00")))
            self._log.info("autopilot: %s", text.rstrip("\x00"))
        for cb in self.on_message:
            cb(msg)

    def _boot_s(self) -> float:
        """The autopilot's clock as of its last position (nan before one)."""
        p = self.state.position
        return math.nan if p is None else p.boot_s

    def _battery(self, reading: BatteryReading, refused: list[str]) -> None:
        self.gate.refused.update(refused)
        self.state.battery = reading

    def _check_waiters(self) -> None:
        keep = []
        for cond, fut in self._waiters:
            if fut.done():
                continue
            if cond():
                fut.set_result(None)
            else:
                keep.append((cond, fut))
        self._waiters = keep

    async def wait_for(self, cond: Callable[[], bool], timeout_s: float, what: str) -> None:
        """Wait until `cond()` holds, checked after every received datagram.

        Raises `TimeoutError` naming `what` after `timeout_s` (wall clock, monotonic).
        """
        if cond():
            return
        if self._loop is None:
            raise RuntimeError("Wire.open() first")
        fut: asyncio.Future[None] = self._loop.create_future()
        self._waiters.append((cond, fut))
        try:
            await asyncio.wait_for(fut, timeout_s)
        except TimeoutError:
            raise TimeoutError(f"timed out after {timeout_s:g} s waiting for {what}") from None

    # -- sending (any thread) ------------------------------------------------------------------

    def write(self, buf: bytes) -> None:
        """File-like sink for `self.mav` (pymavlink's encoder): send one frame."""
        self.send_raw(bytes(buf))

    def send_msg(self, msg: Any) -> None:
        """Encode and send one message as sysid/compid of `self.mav` (the pymavlink backend)."""
        if self._verifier is not None:   # pymavlink only counts up: keep it at wall time
            self.mav.signing.timestamp = max(self.mav.signing.timestamp, timestamp_now())
        self.mav.send(msg)

    def send_raw(self, frame: bytes) -> None:
        """Send one MAVLink frame (MAVSDK calls this from its thread)."""
        setpoint = None
        if frame_msg_id(frame) == _SETPOINT_ID:
            if self.hold_setpoints:
                self.dropped_setpoints += 1
                return
            with self._out_lock, contextlib.suppress(mavlink.MAVError):
                setpoint = self._out_parser.decode(bytearray(frame))
        if not self._socket.send(frame):
            return
        now = time.monotonic()
        self.sent += 1
        if self._tlog is not None:
            self._tlog.write(frame)
        if setpoint is not None and self.on_setpoint is not None:
            sent = SetpointSent(now, setpoint.x, setpoint.y, setpoint.z, setpoint.yaw)
            loop = self._loop
            if loop is not None and threading.get_ident() != self._loop_thread:
                with contextlib.suppress(RuntimeError):
                    loop.call_soon_threadsafe(self.on_setpoint, sent)
            else:
                self.on_setpoint(sent)

    @property
    def has_peer(self) -> bool:
        return self._socket.has_peer
