"""Zenoh session configuration, key names and JSON payloads (docs/DESIGN.md section 5).

Peer mode, multicast scouting and gossip off by default, so that processes on one machine meet
only through explicit `--zenoh-listen` / `--zenoh-connect` endpoints and tests on loopback are
deterministic.
Payload parsing is strict: a malformed sample raises `PayloadError`, which callers count and
drop. Every payload is checked for size before it is parsed, and no error of the JSON decoder
(huge integers, deep nesting) escapes as anything but `PayloadError`.
"""

from __future__ import annotations

import argparse
import json
import math
import re
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal

import zenoh

from sar_common.radio_limits import RSS_MAX_DBM, RSS_MIN_DBM
from sar_common.zenoh_security import load_config_file

__all__ = [
    "MAX_BRACKETS",
    "MAX_PAYLOAD_BYTES",
    "RSS_MAX_DBM",
    "RSS_MIN_DBM",
    "PayloadError",
    "Pose",
    "RssSample",
    "TX_ID_RE",
    "add_zenoh_args",
    "alive_key",
    "open_session",
    "pose_key",
    "rss_key",
    "zenoh_config",
]

DEFAULT_UAV = "uav1"
MAX_PAYLOAD_BYTES = 4096
"""A pose or an RSS sample is about 150 bytes; anything over this is refused unparsed."""
MAX_BRACKETS = 16
"""A pose or an RSS sample is one flat JSON object; a payload with more brackets than this is
refused unparsed (deep nesting is what makes the JSON decoder slow, and then recurse too far)."""
_MAX_SEQ = 2**63 - 1
TX_ID_RE = re.compile(r"[A-Za-z0-9._:-]{1,64}")
"""A transmitter id on the wire: a mission's victim id or a MAC address (rf_world's VictimId)."""
_POSE_LIMITS_M = (-1e6, 1e6)  # far beyond any building: a position outside it is garbage


class PayloadError(ValueError):
    """A Zenoh payload is not the JSON object the key's contract says.

    `reason` is the class of the problem, for counters: `too_large`, `not_json`, `malformed`
    (a field missing or of the wrong type) or `out_of_range` (a number outside its physical
    range)."""

    def __init__(self, key: str, problem: str, reason: str = "malformed") -> None:
        self.key = key
        self.problem = problem
        self.reason = reason
        super().__init__(f"{key}: {problem}")


def pose_key(uav: str = DEFAULT_UAV) -> str:
    return f"sar/{uav}/sim/pose"


def rss_key(uav: str = DEFAULT_UAV) -> str:
    return f"sar/{uav}/rf/rss"


def alive_key(uav: str, process: str) -> str:
    return f"sar/{uav}/alive/{process}"


def add_zenoh_args(parser: argparse.ArgumentParser) -> None:
    """Add `--zenoh-connect` and `--zenoh-listen` (repeatable endpoints) and `--zenoh-scout`."""
    g = parser.add_argument_group("zenoh")
    g.add_argument("--zenoh-connect", action="append", default=[], metavar="ENDPOINT",
                   help="endpoint to connect to, e.g. tcp/127.0.0.1:7447 (repeatable)")
    g.add_argument("--zenoh-listen", action="append", default=[], metavar="ENDPOINT",
                   help="endpoint to listen on, e.g. tcp/127.0.0.1:7447 (repeatable)")
    g.add_argument("--zenoh-scout", action="store_true",
                   help="enable multicast scouting (off by default)")
    g.add_argument("--zenoh-config", metavar="FILE", default=None,
                   help="Zenoh's own JSON5 configuration file (e.g. TLS and user/password "
                        "authentication, see sar_common/zenoh_security.py); the endpoints "
                        "above are set on top of it")


def zenoh_config(connect: list[str] | tuple[str, ...] = (),
                 listen: list[str] | tuple[str, ...] = (), *, scout: bool = False,
                 config_file: str | Path | None = None) -> zenoh.Config:
    """A peer-mode config with explicit endpoints; multicast scouting only when asked.

    Without `scout` the session also gossips nothing and autoconnects to nobody: Zenoh's gossip
    would otherwise tell it of every peer its peers meet, and it would connect to a stranger
    that merely connected to one of them (issue 17). It meets only `connect` and whoever
    connects to `listen`.

    `config_file`: a Zenoh configuration file to start from (raises `ZenohConfigError`)."""
    conf = load_config_file(config_file) if config_file else zenoh.Config()
    conf.insert_json5("mode", json.dumps("peer"))
    conf.insert_json5("connect/endpoints", json.dumps(list(connect)))
    conf.insert_json5("listen/endpoints", json.dumps(list(listen)))
    conf.insert_json5("scouting/multicast/enabled", json.dumps(scout))
    conf.insert_json5("scouting/gossip/enabled", json.dumps(scout))
    return conf


def open_session(args: argparse.Namespace) -> zenoh.Session:
    """Open a session from the arguments `add_zenoh_args` added."""
    return zenoh.open(zenoh_config(args.zenoh_connect, args.zenoh_listen,
                                   scout=getattr(args, "zenoh_scout", False),
                                   config_file=getattr(args, "zenoh_config", None)))


def _decode(key: str, payload: bytes | str) -> dict[str, Any]:
    """The payload's JSON object; `PayloadError` for anything else, whatever the decoder raised."""
    if len(payload) > MAX_PAYLOAD_BYTES:
        raise PayloadError(key, f"{len(payload)} bytes, over the {MAX_PAYLOAD_BYTES}-byte limit",
                           "too_large")
    raw = payload.encode(errors="replace") if isinstance(payload, str) else payload
    brackets = raw.count(b"[") + raw.count(b"{")
    if brackets > MAX_BRACKETS:
        raise PayloadError(key, f"{brackets} brackets, nested deeper than a flat sample "
                                f"(at most {MAX_BRACKETS})", "too_large")
    try:
        data = json.loads(payload)
    # ValueError: bad UTF-8 or JSON, an integer of too many digits; RecursionError: nesting;
    # OverflowError and TypeError: defensive, the decoder is not documented to raise only these.
    except (ValueError, RecursionError, OverflowError, TypeError) as exc:
        raise PayloadError(key, f"not JSON: {type(exc).__name__}: {_short(exc)}",
                           "not_json") from None
    if not isinstance(data, dict):
        raise PayloadError(key, f"expected a JSON object, got {type(data).__name__}")
    return data


def _short(value: object, limit: int = 80) -> str:
    """`repr`-like text of a value or error, cut to `limit` characters (a log line stays short)."""
    text = value if isinstance(value, str | BaseException) else repr(value)
    text = str(text)
    return text if len(text) <= limit else text[:limit] + f"... ({len(text)} chars)"


def _number(key: str, data: dict[str, Any], name: str,
            limits: tuple[float, float] | None = None) -> float:
    """Field `name` as a finite float (within `limits`, inclusive, when given)."""
    v = data.get(name)
    f = math.nan
    if not isinstance(v, bool) and isinstance(v, int | float):
        try:
            f = float(v)
        except OverflowError:  # an integer beyond the float range
            f = math.inf
    if not math.isfinite(f):
        raise PayloadError(key, f"field {name!r} must be a finite number, got {_short(v)}")
    if limits is not None and not limits[0] <= f <= limits[1]:
        raise PayloadError(key, f"field {name!r} = {f:.6g} is outside its physical range "
                                f"{limits[0]:g}..{limits[1]:g}", "out_of_range")
    return f


def _integer(key: str, data: dict[str, Any], name: str) -> int:
    """Field `name` as an integer in 0..2^63-1 (a sequence number)."""
    v = data.get(name)
    if isinstance(v, bool) or not isinstance(v, int):
        raise PayloadError(key, f"field {name!r} must be an integer, got {_short(v)}")
    if not 0 <= v <= _MAX_SEQ:
        raise PayloadError(key, f"field {name!r} must be in 0..2^63-1, got {_short(v)}",
                           "out_of_range")
    return v


@dataclass(frozen=True)
class Pose:
    """Ground-truth pose in the plan frame: metres, heading in degrees clockwise from north."""

    t: float
    seq: int
    x: float
    y: float
    z: float
    heading_deg: float

    def to_json(self) -> bytes:
        return json.dumps(asdict(self)).encode()

    @classmethod
    def from_json(cls, payload: bytes | str, key: str = "sim/pose") -> Pose:
        d = _decode(key, payload)
        return cls(t=_number(key, d, "t"), seq=_integer(key, d, "seq"),
                   x=_number(key, d, "x", _POSE_LIMITS_M), y=_number(key, d, "y", _POSE_LIMITS_M),
                   z=_number(key, d, "z", _POSE_LIMITS_M),
                   heading_deg=_number(key, d, "heading_deg"))


@dataclass(frozen=True)
class RssSample:
    """One RSS reading: sim time (s), dBm, carrier (Hz), the heading it was taken at (deg).

    `rss_dbm` is None (JSON null) when the receiver reports no signal: the reading was below its
    sensitivity (docs/DESIGN.md section 4.6). That is a valid sample, not a silent receiver. A
    reading outside `RSS_MIN_DBM..RSS_MAX_DBM` is refused (`PayloadError`, reason
    `out_of_range`). `tx_id`: the transmitter heard (its id, e.g. a MAC address); absent
    (None): the mission's one victim, as before ids existed.
    """

    t: float
    seq: int
    rss_dbm: float | None
    frequency_hz: float
    heading_deg: float
    antenna: Literal["omni", "directional"]
    tx_id: str | None = None
    """The transmitter heard: a mission's `victims[i].id` (rf-world), a real receiver's sender
    MAC; absent: the mission's one victim, as before ids existed."""
    count: int | None = None
    """How many frames the reading aggregates (a real receiver's window; 0 with null)."""

    def to_json(self) -> bytes:
        d = asdict(self)
        for optional in ("tx_id", "count"):
            if d[optional] is None:
                del d[optional]
        return json.dumps(d).encode()

    @classmethod
    def from_json(cls, payload: bytes | str, key: str = "rf/rss") -> RssSample:
        d = _decode(key, payload)
        antenna = d.get("antenna")
        if antenna not in ("omni", "directional"):
            raise PayloadError(key, f"field 'antenna' must be 'omni' or 'directional', "
                                    f"got {_short(antenna)}")
        return cls(t=_number(key, d, "t"), seq=_integer(key, d, "seq"),
                   rss_dbm=_rss_dbm(key, d), frequency_hz=_number(key, d, "frequency_hz"),
                   heading_deg=_number(key, d, "heading_deg"), antenna=antenna,
                   tx_id=_optional_tx_id(key, d), count=_optional_count(key, d))


def _rss_dbm(key: str, d: dict[str, Any]) -> float | None:
    """The `rss_dbm` field: None for JSON null (no signal), else a dBm in the physical range."""
    if "rss_dbm" in d and d["rss_dbm"] is None:
        return None
    return _number(key, d, "rss_dbm", (RSS_MIN_DBM, RSS_MAX_DBM))


def _optional_tx_id(key: str, data: dict[str, Any]) -> str | None:
    v = data.get("tx_id")
    if v is not None and (not isinstance(v, str) or not TX_ID_RE.fullmatch(v)):
        raise PayloadError(key, "field 'tx_id' must be 1..64 characters of A-Za-z0-9._:-, "
                                f"got {_short(v)}")
    return v


def _optional_count(key: str, data: dict[str, Any]) -> int | None:
    if data.get("count") is None:
        return None
    v = _integer(key, data, "count")
    if v < 0:
        raise PayloadError(key, f"field 'count' must be >= 0, got {v}")
    return v
