"""What the ground knows: each drone, the victims found, the beliefs, the last events.

The pure core of `companion ground`: `GroundView.apply(topic, payload)` validates one MQTT
message (DESIGN section 7: `sar/<uav>/status`, `telemetry`, `events`, `belief`) and returns the
update the page gets, or None for anything it cannot use (bad topic, not JSON, a field of the
wrong type or not finite, a duplicate event). Nothing from the wire goes to the page
unchecked, and nothing from the wire can raise here.
"""

from __future__ import annotations

import base64
import binascii
import collections
import json
import math
import re
from dataclasses import dataclass, field
from typing import Any

__all__ = ["KINDS", "GroundView", "UAV_ID"]

KINDS = ("status", "telemetry", "events", "belief")
UAV_ID = re.compile(r"[A-Za-z0-9_.-]{1,64}")
VICTIM_ID = re.compile(r"[A-Za-z0-9_.:-]{1,64}")  # a phone's tx_id: an id or a MAC address
MAX_PAYLOAD = 512 * 1024
TRAIL_POINTS = 5000
EVENTS_KEPT = 50
MAX_CELLS = 1 << 20


class _Bad(ValueError):
    """A message the ground drops."""


@dataclass
class _Uav:
    uav: str
    state: str | None = None
    x: float | None = None
    y: float | None = None
    z: float | None = None
    heading_deg: float | None = None
    rss_dbm: float | None = None
    steps: int | None = None
    t: float | None = None
    trail: collections.deque[tuple[float, float]] = field(
        default_factory=lambda: collections.deque(maxlen=TRAIL_POINTS))

    def json(self, *, trail: bool) -> dict[str, Any]:
        body: dict[str, Any] = {"uav": self.uav, "state": self.state, "x": self.x, "y": self.y,
                                "z": self.z, "heading_deg": self.heading_deg,
                                "rss_dbm": self.rss_dbm, "steps": self.steps, "t": self.t}
        if trail:
            body["trail"] = [list(p) for p in self.trail]
        return body


class GroundView:
    """The ground's picture of the search, built from MQTT messages."""

    def __init__(self, *, found_radius_m: float) -> None:
        self.found_radius_m = found_radius_m
        self.uavs: dict[str, _Uav] = {}
        self.victims: dict[str, dict[str, Any]] = {}
        self.beliefs: dict[str, dict[str, Any]] = {}
        self.events: collections.deque[dict[str, Any]] = collections.deque(maxlen=EVENTS_KEPT)
        self._seen_events: set[tuple[str, int]] = set()
        self.dropped = 0
        """Messages refused (bad topic, payload or field)."""

    def snapshot(self) -> dict[str, Any]:
        """Everything, for a page that has just connected."""
        return {"type": "snapshot", "uavs": [u.json(trail=True) for u in self.uavs.values()],
                "victims": list(self.victims.values()), "beliefs": dict(self.beliefs),
                "events": list(self.events)}

    def apply(self, topic: str, payload: bytes) -> list[dict[str, Any]]:
        """The page's updates for one MQTT message (empty when it is dropped)."""
        try:
            uav, kind = _topic(topic)
            if len(payload) > MAX_PAYLOAD:
                raise _Bad("payload too large")
            try:
                body = json.loads(payload)
            except (UnicodeDecodeError, json.JSONDecodeError) as exc:
                raise _Bad("not JSON") from exc
            if not isinstance(body, dict):
                raise _Bad("not a JSON object")
            return getattr(self, f"_{kind}")(uav, body)
        except _Bad:
            self.dropped += 1
            return []

    # -- one handler per topic -----------------------------------------------------------------

    def _drone(self, uav: str) -> _Uav:
        if uav not in self.uavs:
            self.uavs[uav] = _Uav(uav)
        return self.uavs[uav]

    def _telemetry(self, uav: str, body: dict[str, Any]) -> list[dict[str, Any]]:
        x, y, z = _num(body, "x"), _num(body, "y"), _num(body, "z", None)
        heading = _num(body, "heading_deg", None)
        rss = _num(body, "rss_dbm", None)
        state = _text(body, "state", None)
        t = _num(body, "t", None)
        d = self._drone(uav)
        d.x, d.y, d.z, d.heading_deg, d.rss_dbm, d.t = x, y, z, heading, rss, t
        if state is not None:
            d.state = state
        d.trail.append((x, y))
        return [{"type": "uav", "uav": d.json(trail=False), "point": [x, y]}]

    def _status(self, uav: str, body: dict[str, Any]) -> list[dict[str, Any]]:
        state = _text(body, "state")
        pos = body.get("position")
        xy = None
        if isinstance(pos, dict):
            xy = (_num(pos, "x"), _num(pos, "y"))
        rss = _num(body, "rss_dbm", None)
        steps = body.get("steps")
        d = self._drone(uav)
        d.state = state
        d.rss_dbm = rss if rss is not None else d.rss_dbm
        if isinstance(steps, int) and not isinstance(steps, bool) and steps >= 0:
            d.steps = steps
        point = None
        if xy is not None:
            d.x, d.y = xy
            d.z = _num(pos, "z", None) if isinstance(pos, dict) else None
            d.trail.append(xy)
            point = list(xy)
        d.t = _num(body, "t", None)
        return [{"type": "uav", "uav": d.json(trail=False), "point": point}]

    def _events(self, uav: str, body: dict[str, Any]) -> list[dict[str, Any]]:
        kind = _text(body, "event")
        eid = body.get("id")
        if not isinstance(eid, int) or isinstance(eid, bool):
            raise _Bad("event without an integer id")
        if (uav, eid) in self._seen_events:  # delivered at least once: drop a repeat
            return []
        t = _num(body, "t", None)
        found = self._victim(uav, eid, t, body) if kind == "victim_found" else None
        self._seen_events.add((uav, eid))
        note = {"uav": uav, "id": eid, "event": kind, "t": t, "detail": _detail(body)}
        self.events.append(note)
        out: list[dict[str, Any]] = [{"type": "event", "event": note}]
        if found is not None:
            self.victims[found["id"]] = found
            out.append({"type": "victim", "victim": found})
        return out

    def _victim(self, uav: str, eid: int, t: float | None,
                body: dict[str, Any]) -> dict[str, Any]:
        """A found victim: `victim` (its id) if the event names one, else `<uav>-<event id>`."""
        pos = body.get("position")
        if not isinstance(pos, dict):
            raise _Bad("victim_found without a position")
        victim = body.get("victim")
        vid = victim if isinstance(victim, str) and VICTIM_ID.fullmatch(victim) \
            else f"{uav}-{eid}"
        radius = _num(body, "radius_m", None)
        return {"id": vid, "uav": uav, "x": _num(pos, "x"), "y": _num(pos, "y"), "t": t,
                "radius_m": radius if radius is not None and radius > 0
                else self.found_radius_m,
                "rss_dbm": _num(body, "rss_dbm", None),
                "reason": _text(body, "reason", None)}

    def _belief(self, uav: str, body: dict[str, Any]) -> list[dict[str, Any]]:
        origin = body.get("origin")
        shape = body.get("shape")
        spacing = _num(body, "spacing_m")
        p_max = _num(body, "p_max")
        if not (isinstance(origin, list) and len(origin) == 2 and isinstance(shape, list)
                and len(shape) == 2 and all(isinstance(v, int) and not isinstance(v, bool)
                                            and v > 0 for v in shape)):
            raise _Bad("belief: bad origin or shape")
        ny, nx = shape
        if ny * nx > MAX_CELLS or spacing <= 0:
            raise _Bad("belief: grid too large or spacing not positive")
        ox, oy = _num({"x": origin[0]}, "x"), _num({"y": origin[1]}, "y")
        data = body.get("data")
        if not isinstance(data, str) or body.get("encoding", "u8-base64") != "u8-base64":
            raise _Bad("belief: expected u8-base64 data")
        try:
            raw = base64.b64decode(data, validate=True)
        except (binascii.Error, ValueError) as exc:
            raise _Bad("belief: bad base64") from exc
        if len(raw) != ny * nx:
            raise _Bad("belief: data does not fill the shape")
        target = body.get("target")
        txy = None
        if isinstance(target, list) and len(target) == 2:
            txy = [_num({"v": target[0]}, "v"), _num({"v": target[1]}, "v")]
        clean = {"origin": [ox, oy], "spacing_m": spacing, "shape": [ny, nx],
                 "p_max": p_max, "data": data, "target": txy, "t": _num(body, "t", None)}
        self.beliefs[uav] = clean
        self._drone(uav)
        return [{"type": "belief", "uav": uav, "belief": clean}]


def _topic(topic: str) -> tuple[str, str]:
    parts = topic.split("/")
    if len(parts) != 3 or parts[0] != "sar" or not UAV_ID.fullmatch(parts[1]) or \
            parts[2] not in KINDS:
        raise _Bad(f"not a drone topic: {topic[:80]!r}")
    return parts[1], parts[2]


_MISSING: Any = object()


def _num(body: dict[str, Any], key: str, default: Any = _MISSING) -> Any:
    """A finite number at `key`; `default` when it is absent or null (if one is given)."""
    value = body.get(key)
    if value is None:
        if default is _MISSING:
            raise _Bad(f"{key}: missing")
        return default
    if isinstance(value, bool) or not isinstance(value, int | float) or \
            not math.isfinite(value):
        raise _Bad(f"{key}: not a finite number")
    return float(value)


def _text(body: dict[str, Any], key: str, default: Any = _MISSING) -> Any:
    value = body.get(key)
    if value is None:
        if default is _MISSING:
            raise _Bad(f"{key}: missing")
        return default
    if not isinstance(value, str):
        raise _Bad(f"{key}: not a string")
    return value[:200]


def _detail(body: dict[str, Any]) -> str:
    """One short line about an event, for the page's log."""
    parts = []
    for key in ("reason", "command", "action", "detail"):
        value = body.get(key)
        if isinstance(value, str | int | float) and not isinstance(value, bool):
            parts.append(f"{key} {value}")
    return "; ".join(parts)[:200]
