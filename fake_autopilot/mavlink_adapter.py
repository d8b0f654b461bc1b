"""The one module that touches pymavlink: datagrams to typed values, `Msg` to frames.

Each UDP datagram is framed on its own (a truncated frame never swallows the next datagram).
MAVLink 1 frames, bad CRCs, truncated frames, stray bytes and undecodable payloads are counted
in `Codec.counters` and dropped. The dialect module is imported directly: no mavutil, no
environment switches, no module globals changed.
"""

from __future__ import annotations

import struct
from collections import Counter
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as dialect

from fake_autopilot.protocol import (
    Accepted,
    Command,
    GpsGlobalOrigin,
    Heartbeat,
    Inbound,
    MissionClearAll,
    MissionCount,
    MissionRequestList,
    Msg,
    Other,
    ParamRequestList,
    ParamRequestRead,
    ParamSet,
    PositionTarget,
    RequestDataStream,
    SetMode,
)
from sar_common.mav.signing import Refusal, SigningKey, Verifier, timestamp_now
from sar_common.mav.wire import (
    HEADER_LEN,
    INCOMPAT_SIGNED,
    MAVLINK1_HEADER_LEN,
    MAVLINK1_STX,
    MAVLINK2_STX,
    frame_len,
    mavlink1_frame_len,
)

__all__ = ["Codec", "Encoder", "split_frames", "stream_cut"]

_ACCEPTED_ONLY = frozenset({"ODOMETRY", "VISION_POSITION_ESTIMATE", "TIMESYNC",
                            "SYSTEM_TIME", "GPS_INPUT", "ATT_POS_MOCAP"})
_CLASSES: dict[str, Any] = {}


def _message_class(name: str) -> Any:
    cls = _CLASSES.get(name)
    if cls is None:
        cls = getattr(dialect, f"MAVLink_{name.lower()}_message")
        _CLASSES[name] = cls
    return cls


def split_frames(data: bytes, counters: Counter[str]) -> list[bytes]:
    """The complete MAVLink 2 frames in one datagram (CRC not yet checked).

    Bytes outside frames count as `garbage_bytes`, MAVLink 1 frames as `mavlink1`, frames cut
    short as `truncated`.
    """
    frames: list[bytes] = []
    i, n = 0, len(data)
    while i < n:
        b = data[i]
        if b == MAVLINK2_STX:
            if i + HEADER_LEN > n:
                counters["truncated"] += 1
                break
            plen, incompat = data[i + 1], data[i + 2]
            if incompat & ~INCOMPAT_SIGNED:
                counters["bad_header"] += 1
                i += 1
                continue
            flen = frame_len(plen, incompat)
            if i + flen > n:
                counters["truncated"] += 1
                i += 1
                continue
            frames.append(data[i:i + flen])
            i += flen
        elif b == MAVLINK1_STX:
            if i + MAVLINK1_HEADER_LEN + 2 <= n and i + mavlink1_frame_len(data[i + 1]) <= n:
                counters["mavlink1"] += 1
                i += mavlink1_frame_len(data[i + 1])
            else:
                counters["truncated"] += 1
                i += 1
        else:
            counters["garbage_bytes"] += 1
            i += 1
    return frames


def stream_cut(buf: bytes | bytearray) -> int:
    """How many leading bytes of a TCP byte stream are whole (frames, MAVLink 1 frames or
    stray bytes): the rest, a frame still arriving, waits for more bytes."""
    i, n = 0, len(buf)
    while i < n:
        b = buf[i]
        if b == MAVLINK2_STX:
            if i + 3 > n:
                return i
            if buf[i + 2] & ~INCOMPAT_SIGNED:      # not a real header: a stray byte
                i += 1
                continue
            flen = frame_len(buf[i + 1], buf[i + 2])
            if i + flen > n:
                return i
            i += flen
        elif b == MAVLINK1_STX:
            if i + 2 > n:
                return i
            flen = mavlink1_frame_len(buf[i + 1])
            if i + flen > n:
                return i
            i += flen
        else:
            i += 1
    return n


def _s(v: Any) -> str:
    return v if isinstance(v, str) else bytes(v).split(b"\0", 1)[0].decode("ascii", "replace")


def _typed(m: Any) -> Inbound | None:
    """The typed value of a decoded pymavlink message (None: nothing we use)."""
    t = m.get_type()
    ss, sc = m.get_srcSystem(), m.get_srcComponent()
    if t == "HEARTBEAT":
        return Heartbeat(ss, sc, m.type, m.autopilot)
    if t == "COMMAND_LONG":
        return Command(ss, sc, m.command, (m.param1, m.param2, m.param3, m.param4, m.param5,
                                           m.param6, m.param7), m.target_system,
                       m.target_component)
    if t == "COMMAND_INT":
        return Command(ss, sc, m.command, (m.param1, m.param2, m.param3, m.param4,
                                           float(m.x), float(m.y), m.z), m.target_system,
                       m.target_component, is_int=True, frame=m.frame)
    if t == "SET_MODE":
        return SetMode(ss, sc, m.target_system, m.base_mode, m.custom_mode)
    if t == "SET_POSITION_TARGET_LOCAL_NED":
        return PositionTarget(ss, sc, m.target_system, m.target_component,
                              m.coordinate_frame, m.type_mask, m.x, m.y, m.z, m.vx, m.vy,
                              m.vz, m.yaw, m.yaw_rate)
    if t == "PARAM_REQUEST_READ":
        return ParamRequestRead(ss, sc, m.target_system, m.target_component,
                                _s(m.param_id), m.param_index)
    if t == "PARAM_REQUEST_LIST":
        return ParamRequestList(ss, sc, m.target_system, m.target_component)
    if t == "PARAM_SET":
        return ParamSet(ss, sc, m.target_system, m.target_component, _s(m.param_id),
                        struct.pack("<f", m.param_value), m.param_type)
    if t == "MISSION_REQUEST_LIST":
        return MissionRequestList(ss, sc, m.target_system, m.target_component,
                                  getattr(m, "mission_type", 0))
    if t == "MISSION_COUNT":
        return MissionCount(ss, sc, m.target_system, m.target_component, m.count,
                            getattr(m, "mission_type", 0))
    if t == "MISSION_CLEAR_ALL":
        return MissionClearAll(ss, sc, m.target_system, m.target_component,
                               getattr(m, "mission_type", 0))
    if t == "SET_GPS_GLOBAL_ORIGIN":
        return GpsGlobalOrigin(ss, sc, m.target_system, m.latitude, m.longitude, m.altitude)
    if t == "REQUEST_DATA_STREAM":
        return RequestDataStream(ss, sc, m.target_system, m.target_component,
                                 m.req_stream_id, float(m.req_message_rate),
                                 bool(m.start_stop))
    if t in _ACCEPTED_ONLY:
        return Accepted(ss, sc, t)
    return Other(ss, sc, t)


class Codec:
    """Decoder for inbound datagrams; counts what it drops.

    With a signing `verifier`, a frame that decodes but is unsigned, wrongly signed or
    replayed is dropped too, and counted in `refused` by reason (`Refusal`).
    """

    def __init__(self, verifier: Verifier | None = None) -> None:
        self._mav = dialect.MAVLink(None, 1, 1)
        self._mav.robust_parsing = True
        self.counters: Counter[str] = Counter()
        self.verifier = verifier
        self.refused: Counter[str] = Counter({r.value: 0 for r in Refusal}) if verifier \
            else Counter()

    def decode(self, data: bytes) -> tuple[list[Inbound], list[bytes]]:
        """Typed messages of one datagram, and the raw frames that decoded (for the tlog)."""
        out: list[Inbound] = []
        good: list[bytes] = []
        for frame in split_frames(data, self.counters):
            try:
                m = self._mav.decode(bytearray(frame))
            except Exception:  # noqa: BLE001 - any undecodable frame is dropped and counted
                self.counters["bad_crc"] += 1
                continue
            if isinstance(m, dialect.MAVLink_unknown) or m.get_type() == "UNKNOWN":
                self.counters["unknown_msgid"] += 1
                continue
            if self.verifier is not None:
                refusal = self.verifier.check(frame)
                if refusal is not None:
                    self.refused[refusal.value] += 1
                    continue
            try:
                typed = _typed(m)
            except Exception:  # noqa: BLE001 - malformed fields (e.g. bad strings)
                self.counters["bad_fields"] += 1
                continue
            if typed is not None:
                out.append(typed)
                good.append(frame)
        return out, good

    @property
    def bad_frames(self) -> int:
        c = self.counters
        return (c["bad_crc"] + c["truncated"] + c["mavlink1"] + c["bad_header"]
                + c["unknown_msgid"] + c["bad_fields"] + (1 if c["garbage_bytes"] else 0))


class Encoder:
    """Frames `Msg` values as MAVLink 2 from sysid 1 compid 1, with its own sequence; signed
    with `signing` (link id `link_id`) when given."""

    def __init__(self, system: int = 1, component: int = 1, *,
                 signing: SigningKey | None = None, link_id: int = 0) -> None:
        self._mav = dialect.MAVLink(None, system, component)
        self._signed = signing is not None
        if signing is not None:
            self._mav.signing.secret_key = signing.secret
            self._mav.signing.link_id = link_id & 0xFF
            self._mav.signing.sign_outgoing = True

    def encode(self, msg: Msg) -> bytes:
        if self._signed:   # pymavlink only counts up from where it was: keep it at wall time
            sig = self._mav.signing
            sig.timestamp = max(sig.timestamp, timestamp_now())
        cls = _message_class(msg.name)
        names = cls.fieldnames
        kwargs = {k: (v.encode("ascii", "replace") if isinstance(v, str) else v)
                  for k, v in msg.fields.items() if k in names}
        return bytes(cls(**kwargs).pack(self._mav))
