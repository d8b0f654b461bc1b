"""The receiver tests' support: captures written with scapy from a known schedule, a real Zenoh
subscriber to the RSS key, and the expected readings computed from the schedule alone.

The expected readings are worked out here from what was written (times, powers, senders), not
by the receiver's own code, so the tests compare the receiver against the truth.
"""

from __future__ import annotations

import math
import statistics
import threading
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import zenoh
from scapy.layers.dot11 import (
    Dot11,
    Dot11Beacon,
    Dot11Elt,
    Dot11ProbeReq,
    RadioTap,
)
from scapy.packet import Raw
from scapy.utils import RawPcapWriter
from testkit import wait_until

from sar_common.zenoh import RssSample, rss_key, zenoh_config

__all__ = ["AP", "PHONES", "Frame", "RssRecorder", "expected_readings", "write_capture"]

PHONES = ("02:00:00:00:00:01", "02:00:00:00:00:02", "02:00:00:00:00:03")
AP = "02:00:00:00:0a:01"
BROADCAST = "ff:ff:ff:ff:ff:ff"


@dataclass(frozen=True)
class Frame:
    """One frame to write: capture time (s), sender, power (dBm) and what kind of frame.

    `kind`: probe (a phone's probe request), data (a phone's data frame to the AP), beacon (the
    AP's), ack (a control frame, no sender), nopower (a probe request whose radiotap has no
    dBm_AntSignal), badfcs (a probe request the adapter flagged), garbage (not 802.11)."""

    t: float
    mac: str
    dbm: int
    kind: str = "probe"
    antenna: int | None = None
    channel_mhz: int = 2437

    @property
    def counts(self) -> bool:
        """Whether a receiver should take it (a station's frame with a good power)."""
        return self.kind in ("probe", "data")


def _radiotap(f: Frame) -> Any:
    present = "Flags+Channel" + ("" if f.kind == "nopower" else "+dBm_AntSignal") + \
        ("+Antenna" if f.antenna is not None else "")
    fields: dict[str, Any] = {"present": present, "ChannelFrequency": f.channel_mhz,
                              "ChannelFlags": "2GHz+CCK" if f.channel_mhz < 3000 else "5GHz+OFDM",
                              "Flags": "badFCS" if f.kind == "badfcs" else 0}
    if f.kind != "nopower":
        fields["dBm_AntSignal"] = f.dbm
    if f.antenna is not None:
        fields["Antenna"] = f.antenna
    return RadioTap(**fields)


def frame_bytes(f: Frame) -> bytes:
    """The frame as an adapter in monitor mode would hand it over (radiotap + 802.11)."""
    rt = _radiotap(f)
    if f.kind in ("probe", "nopower", "badfcs"):
        body = Dot11(type=0, subtype=4, addr1=BROADCAST, addr2=f.mac, addr3=BROADCAST) / \
            Dot11ProbeReq() / Dot11Elt(ID=0, info=b"")
    elif f.kind == "data":
        body = Dot11(type=2, subtype=0, FCfield="to_DS", addr1=AP, addr2=f.mac, addr3=AP) / \
            Raw(b"\xaa\xaa\x03\x00\x00\x00\x08\x00" + bytes(20))
    elif f.kind == "beacon":
        body = Dot11(type=0, subtype=8, addr1=BROADCAST, addr2=f.mac, addr3=f.mac) / \
            Dot11Beacon() / Dot11Elt(ID=0, info=b"building")
    elif f.kind == "ack":
        body = Dot11(type=1, subtype=13, addr1=f.mac)
    elif f.kind == "garbage":
        return bytes(rt)[:5]   # a radiotap header cut short: nothing to dissect
    else:
        raise ValueError(f"unknown frame kind {f.kind!r}")
    return bytes(rt / body)


def write_capture(path: Path, frames: Iterable[Frame], *, t0: float = 1_700_000_000.0) -> Path:
    """A radiotap pcap (link type 127) of `frames`, their times offset by `t0` (epoch s)."""
    cache: dict[tuple[Any, ...], bytes] = {}
    with RawPcapWriter(str(path), linktype=127, sync=False) as w:
        w.write_header(None)
        for f in frames:
            key = (f.mac, f.dbm, f.kind, f.antenna, f.channel_mhz)
            data = cache.get(key)
            if data is None:
                data = cache[key] = frame_bytes(f)
            t = t0 + f.t
            sec = math.floor(t)
            w.write_packet(data, sec=sec, usec=round((t - sec) * 1e6))
    return path


def expected_readings(frames: list[Frame], window_s: float, *, offset_db: float = 0.0,
                      macs: Iterable[str] = ()) -> list[tuple[int, str, float | None, int]]:
    """(window index, sender, median dBm or None, count) for every window of the capture, for
    the senders that count; a sender with no frame in a window gets (k, mac, None, 0).

    Windows start at the first frame (of any kind); every counted sender is followed from its
    first frame on (the tests' captures are shorter than the receiver's forget time)."""
    t_first = min(f.t for f in frames)
    last_k = max(math.floor((f.t - t_first) / window_s) for f in frames)
    per: dict[tuple[int, str], list[float]] = {}
    first_k: dict[str, int] = {m: 0 for m in macs}
    for f in frames:
        if not f.counts or (macs and f.mac not in macs):
            continue
        k = math.floor((f.t - t_first) / window_s)
        per.setdefault((k, f.mac), []).append(f.dbm + offset_db)
        first_k[f.mac] = min(first_k.get(f.mac, k), k)
    out = []
    for k in range(last_k + 1):
        for mac in sorted(first_k):
            if k < first_k[mac]:
                continue
            values = per.get((k, mac), [])
            out.append((k, mac, statistics.median(values) if values else None, len(values)))
    return out


class RssRecorder:
    """A real Zenoh subscriber to `sar/<uav>/rf/rss`, listening on `port`; keeps every sample."""

    def __init__(self, port: int, uav: str) -> None:
        self.endpoint = f"tcp/127.0.0.1:{port}"
        self.samples: list[RssSample] = []
        self.bad: list[str] = []
        self._lock = threading.Lock()
        self._session = zenoh.open(zenoh_config(listen=[self.endpoint]))
        self._sub = self._session.declare_subscriber(rss_key(uav), self._on_sample)
        self.session = self._session

    def _on_sample(self, sample: Any) -> None:
        try:
            parsed = RssSample.from_json(sample.payload.to_bytes())
        except ValueError as exc:
            with self._lock:
                self.bad.append(str(exc))
            return
        with self._lock:
            self.samples.append(parsed)

    def snapshot(self) -> list[RssSample]:
        with self._lock:
            return list(self.samples)

    def wait_for(self, n: int, timeout_s: float) -> list[RssSample]:
        wait_until(lambda: len(self.snapshot()) >= n, timeout_s, f"{n} RSS samples")
        return self.snapshot()

    def close(self) -> None:
        self._sub.undeclare()
        self._session.close()

    def __enter__(self) -> RssRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
