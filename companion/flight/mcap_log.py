"""The flight record as MCAP (`flight.mcap`, beside `flight.jsonl`): what Foxglove plays back.

One JSON-encoded channel per kind of thing, each with a JSON schema; log times are wall
nanoseconds (Unix epoch) taken on the monotonic clock from the flight's start, so they never
go backwards. Every flight-log line goes to exactly one of `/decision` (a `step`), `/status`,
`/events` or `/flight_log` (any other kind); a step also gives one `/reading` and, when it
flew a move, one `/setpoint`. `/pose` (foxglove.PoseInFrame, plan frame, z up), `/mavlink`
(the vehicle's heartbeat state) and `/belief` (foxglove.Grid of the quantised posterior, and
the raw `BeliefGrid` payload on `/belief_grid`) are MCAP-only.

Messages are kept in chunks of `CHUNK_BYTES` until written: a crash loses at most the last one
(the flight log, written line by line, keeps everything).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import IO, Any

from mcap.writer import CompressionType, Writer

__all__ = ["CHANNELS", "FLIGHT_LOG_CHANNELS", "McapLog", "channel_of", "last_message"]

CHUNK_BYTES = 64 * 1024

_NUM = {"type": ["number", "null"]}
_OBJ: dict[str, Any] = {"type": "object"}

CHANNELS: dict[str, tuple[str, dict[str, Any]]] = {
    "/pose": ("foxglove.PoseInFrame", {"type": "object", "properties": {
        "timestamp": {"type": "object", "properties": {"sec": {"type": "integer"},
                                                       "nsec": {"type": "integer"}}},
        "frame_id": {"type": "string"},
        "pose": {"type": "object", "properties": {
            "position": {"type": "object", "properties": {"x": _NUM, "y": _NUM, "z": _NUM}},
            "orientation": {"type": "object", "properties": {
                "x": _NUM, "y": _NUM, "z": _NUM, "w": _NUM}}}},
        "heading_deg": _NUM}}),
    "/reading": ("sar.Reading", {"type": "object", "properties": {
        "step": {"type": "integer"}, "rss_dbm": _NUM, "rss_seq": {"type": ["integer", "null"]},
        "rss_t": _NUM, "xy": {"type": "array", "items": {"type": "number"}}}}),
    "/setpoint": ("sar.Setpoint", {"type": "object", "properties": {
        "step": {"type": "integer"}, "north_m": _NUM, "east_m": _NUM,
        "target_xy": {"type": "array", "items": {"type": "number"}},
        "action": {"type": "string"}}}),
    "/decision": ("sar.Decision", {"type": "object", "properties": {
        "step": {"type": "integer"}, "action": {"type": "string"},
        "outcome": {"type": "string"}, "decide_ms": _NUM}, "additionalProperties": True}),
    "/status": ("sar.Status", {"type": "object", "properties": {"state": {"type": "string"}}}),
    "/events": ("sar.Event", {"type": "object", "properties": {
        "event": {"type": "string"}, "id": {"type": "integer"}, "uav": {"type": "string"}},
        "additionalProperties": True}),
    "/flight_log": ("sar.FlightLogLine", {"type": "object", "properties": {
        "kind": {"type": "string"}}, "additionalProperties": True}),
    "/mavlink": ("sar.MavlinkStatus", {"type": "object", "properties": {
        "armed": {"type": "boolean"}, "custom_mode": {"type": ["integer", "null"]},
        "system_status": {"type": ["integer", "null"]},
        "landed_state": {"type": ["integer", "null"]}, "autopilot": {"type": ["integer", "null"]},
        "heartbeat_age_s": _NUM, "yaw_deg": _NUM}}),
    "/belief": ("foxglove.Grid", {"type": "object", "properties": {
        "timestamp": _OBJ, "frame_id": {"type": "string"}, "pose": _OBJ,
        "column_count": {"type": "integer"}, "cell_size": _OBJ,
        "row_stride": {"type": "integer"}, "cell_stride": {"type": "integer"},
        "fields": {"type": "array"}, "data": {"type": "string", "contentEncoding": "base64"}}}),
    "/belief_grid": ("sar.BeliefGrid", {"type": "object", "properties": {
        "origin": {"type": "array"}, "spacing_m": {"type": "number"}, "shape": {"type": "array"},
        "p_max": {"type": "number"}, "data": {"type": "string"}, "target": {}}}),
}
"""topic -> (schema name, JSON schema)."""

FLIGHT_LOG_CHANNELS = ("/decision", "/status", "/events", "/flight_log")
"""The channels that hold the flight-log lines, one line each."""


def channel_of(kind: str) -> str:
    """The channel of a flight-log line of this kind."""
    return {"step": "/decision", "status": "/status", "event": "/events"}.get(kind,
                                                                              "/flight_log")


class McapLog:
    """Writes `flight.mcap`; `close()` writes its index (a file without it still reads)."""

    def __init__(self, path: Path, *, t0_unix_ns: int) -> None:
        self.path = path
        self._fh: IO[bytes] | None = open(path, "wb")  # noqa: SIM115 - closed in close()
        self._writer = Writer(self._fh, chunk_size=CHUNK_BYTES,
                              compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="uav-rf-sar")
        self._t0 = t0_unix_ns
        self._ids: dict[str, int] = {}
        self._seq = 0
        self.counts: dict[str, int] = {}

    def write(self, topic: str, elapsed_s: float, message: dict[str, Any]) -> None:
        """One message on `topic` at `elapsed_s` after the flight's start."""
        if self._fh is None:
            return
        channel = self._ids.get(topic)
        if channel is None:
            name, schema = CHANNELS[topic]
            schema_id = self._writer.register_schema(
                name=name, encoding="jsonschema", data=json.dumps(schema).encode())
            channel = self._writer.register_channel(topic=topic, message_encoding="json",
                                                    schema_id=schema_id)
            self._ids[topic] = channel
        t = self._t0 + int(elapsed_s * 1e9)
        self._seq += 1
        data = json.dumps(_finite(message), allow_nan=False).encode()
        self._writer.add_message(channel_id=channel, log_time=t, publish_time=t, data=data,
                                 sequence=self._seq)
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def line(self, t: float, line: dict[str, Any]) -> None:
        """A flight-log line (`{"t", "kind", ...}`) on its channels, at `t` seconds after the
        start (an event's line has the event's own Unix time in `t`)."""
        kind = str(line["kind"])
        clean: dict[str, Any] = _finite(line)
        self.write(channel_of(kind), t, clean)
        if kind != "step":
            return
        step = clean.get("step")
        self.write("/reading", t, {"step": step, "rss_dbm": clean.get("rss_dbm"),
                                   "rss_seq": clean.get("rss_seq"), "rss_t": clean.get("rss_t"),
                                   "xy": clean.get("xy")})
        ned = clean.get("target_ned")
        if isinstance(ned, list) and len(ned) == 2:
            self.write("/setpoint", t, {"step": step, "north_m": ned[0], "east_m": ned[1],
                                        "target_xy": clean.get("target_xy"),
                                        "action": clean.get("action")})

    def pose(self, elapsed_s: float, x: float, y: float, z: float,
             heading_deg: float | None) -> None:
        """The vehicle's pose in the plan frame (x east, y north, z up); yaw from the compass
        heading (0 north, clockwise) turned into a rotation about z from x."""
        t_ns = self._t0 + int(elapsed_s * 1e9)
        yaw = 0.0 if heading_deg is None else math.radians(90.0 - heading_deg)
        self.write("/pose", elapsed_s, {
            "timestamp": {"sec": t_ns // 10**9, "nsec": t_ns % 10**9}, "frame_id": "plan",
            "pose": {"position": {"x": x, "y": y, "z": z},
                     "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2),
                                     "w": math.cos(yaw / 2)}},
            "heading_deg": heading_deg})

    def belief(self, elapsed_s: float, body: dict[str, Any]) -> None:
        """A belief snapshot (`BeliefGrid.json`): raw, and as a foxglove.Grid of uint8."""
        t_ns = self._t0 + int(elapsed_s * 1e9)
        ny, nx = body["shape"]
        s = float(body["spacing_m"])
        ox, oy = body["origin"]
        self.write("/belief_grid", elapsed_s, body)
        self.write("/belief", elapsed_s, {
            "timestamp": {"sec": t_ns // 10**9, "nsec": t_ns % 10**9}, "frame_id": "plan",
            "pose": {"position": {"x": ox - s / 2, "y": oy - s / 2, "z": 0.0},
                     "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
            "column_count": nx, "cell_size": {"x": s, "y": s}, "row_stride": nx,
            "cell_stride": 1, "fields": [{"name": "p", "offset": 0, "type": 1}],
            "data": body["data"], "rows": ny})

    def close(self) -> None:
        if self._fh is not None:
            self._writer.finish()
            self._fh.close()
            self._fh = None


def last_message(path: Path, topic: str) -> dict[str, Any] | None:
    """The last message on `topic` of an MCAP file, None if there is none or the file cannot
    be read (a flight that died leaves a file without its index: read as a stream)."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    last = None
    try:
        with open(path, "rb") as fh:
            for _schema, _channel, message in make_reader(fh).iter_messages(topics=[topic]):
                last = message.data
    except (OSError, McapError, ValueError, EOFError):
        pass
    if last is None:
        return None
    try:
        body = json.loads(last)
    except ValueError:
        return None
    return body if isinstance(body, dict) else None


def _finite(value: Any) -> Any:
    """`value` as JSON can hold it: NaN and infinities become null (JSON has none)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    if isinstance(value, str | int | bool) or value is None:
        return value
    item = getattr(value, "item", None)  # numpy scalars
    return _finite(item()) if callable(item) else str(value)
