"""Telemetry scheduling: which message each link streams and when, and the geodesy of the
fixed origin (flat earth) that the global-position messages use.

`Streams` is the scheduler (pure: it is handed the wall time); the messages themselves are
built by `messages`. Intervals are in simulated seconds, so at `--speed K` a 10 Hz stream goes
out at 10 K Hz wall time, capped at `MAX_WALL_HZ` per stream. The heartbeat is not a stream:
the shell sends it at 1 Hz simulated time (never slower than 1 Hz wall) on every link, plus at
once on mode changes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import IntEnum

from fake_autopilot.protocol import STREAM_IDS
from sar_common.mav.ids import MsgId

__all__ = ["DATA_STREAM_GROUPS", "MAX_WALL_HZ", "DataStream", "Streams", "euler_to_quaternion",
           "global_to_ned", "ned_to_global"]

MAX_WALL_HZ = 250.0
EARTH_RADIUS_M = 6378137.0



class DataStream(IntEnum):
    """MAV_DATA_STREAM (REQUEST_DATA_STREAM `req_stream_id`; 0 = all)."""

    ALL = 0
    RAW_SENSORS = 1
    EXTENDED_STATUS = 2
    POSITION = 6
    EXTRA1 = 10
    EXTRA2 = 11
    EXTRA3 = 12


# REQUEST_DATA_STREAM groups as ArduPilot maps them, restricted to ours.
DATA_STREAM_GROUPS: dict[int, tuple[MsgId, ...]] = {
    DataStream.RAW_SENSORS: (MsgId.SYS_STATUS, MsgId.GPS_RAW_INT,
                             MsgId.HOME_POSITION),   # (+ home, cheap)
    DataStream.EXTENDED_STATUS: (MsgId.SYS_STATUS, MsgId.GPS_RAW_INT, MsgId.BATTERY_STATUS,
                                 MsgId.EXTENDED_SYS_STATE),
    DataStream.POSITION: (MsgId.LOCAL_POSITION_NED, MsgId.GLOBAL_POSITION_INT),
    DataStream.EXTRA1: (MsgId.ATTITUDE,),
    DataStream.EXTRA2: (MsgId.VFR_HUD,),
    DataStream.EXTRA3: (MsgId.EKF_STATUS_REPORT,),
}


def euler_to_quaternion(roll: float, pitch: float, yaw: float) -> list[float]:
    """[w, x, y, z] of the ZYX Euler angles (rad)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return [cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy]


def ned_to_global(lat0_deg: float, lon0_deg: float, n: float, e: float
                  ) -> tuple[float, float]:
    """Flat-earth (lat, lon) degrees of a NED offset (m) from (lat0, lon0)."""
    lat = lat0_deg + math.degrees(n / EARTH_RADIUS_M)
    lon = lon0_deg + math.degrees(e / (EARTH_RADIUS_M * math.cos(math.radians(lat0_deg))))
    return lat, lon


def global_to_ned(lat0_deg: float, lon0_deg: float, lat_deg: float, lon_deg: float
                  ) -> tuple[float, float]:
    """Inverse of `ned_to_global` (m)."""
    n = math.radians(lat_deg - lat0_deg) * EARTH_RADIUS_M
    e = math.radians(lon_deg - lon0_deg) * EARTH_RADIUS_M * math.cos(math.radians(lat0_deg))
    return n, e


@dataclass
class _LinkStreams:
    interval_s: dict[int, float] = field(default_factory=dict)   # sim seconds; <0 disabled
    next_due: dict[int, float] = field(default_factory=dict)     # wall time


class Streams:
    """Which message each link streams, how often, and when each is next due."""

    def __init__(self, default_hz: Mapping[int, float]) -> None:
        self._default_hz = dict(default_hz)
        self._links: dict[int, _LinkStreams] = {}

    def add_link(self, link: int) -> None:
        ls = _LinkStreams()
        for mid, hz in self._default_hz.items():
            ls.interval_s[mid] = 1.0 / hz
        self._links[link] = ls

    def set_interval_us(self, link: int, msg_id: int, interval_us: float) -> None:
        """SET_MESSAGE_INTERVAL semantics: -1 disables, 0 restores the default, > 0 sets."""
        ls = self._links.get(link)
        if ls is None or msg_id not in STREAM_IDS or msg_id == MsgId.HEARTBEAT:
            return
        if interval_us < 0:
            ls.interval_s.pop(msg_id, None)
        elif interval_us == 0:
            hz = self._default_hz.get(msg_id)
            if hz:
                ls.interval_s[msg_id] = 1.0 / hz
            else:
                ls.interval_s.pop(msg_id, None)
        else:
            ls.interval_s[msg_id] = max(interval_us * 1e-6, 1e-3)
        ls.next_due.pop(msg_id, None)

    def set_rate_hz(self, link: int, msg_id: int, hz: float) -> None:
        self.set_interval_us(link, msg_id, 1e6 / hz if hz > 0 else -1)

    def interval_us(self, link: int, msg_id: int) -> int:
        """GET_MESSAGE_INTERVAL: -1 if not streamed, 0 if not a message we can stream."""
        if msg_id == MsgId.HEARTBEAT:
            return 1_000_000
        if msg_id not in STREAM_IDS:
            return 0
        ls = self._links.get(link)
        if ls is None or msg_id not in ls.interval_s:
            return -1
        return int(round(ls.interval_s[msg_id] * 1e6))

    def due(self, now_wall: float, speed: float) -> list[tuple[int, int]]:
        """(link, msg id) pairs due now; reschedules them."""
        out: list[tuple[int, int]] = []
        for link, ls in self._links.items():
            for mid, interval in ls.interval_s.items():
                nd = ls.next_due.get(mid)
                if nd is None or now_wall >= nd:
                    out.append((link, mid))
                    step = max(interval / speed, 1.0 / MAX_WALL_HZ)
                    base = now_wall if nd is None or now_wall - nd > step else nd
                    ls.next_due[mid] = base + step
        return out

    def next_deadline(self) -> float | None:
        """Earliest wall time any stream is due (None: nothing scheduled)."""
        times = [t for ls in self._links.values() for t in ls.next_due.values()]
        return min(times) if times else None
