"""Radiotap captures written with scapy from a known schedule, shared by the receiver's tests
(tests/rf_receiver) and the flight on a replayed capture (tests/flight): what two areas share
sits beside testkit.

A `Frame` says what to write (time, sender, power, kind); `write_capture` writes a pcap with
link type 127 (radiotap + 802.11), as an adapter in monitor mode hands frames over.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from scapy.layers.dot11 import (
    Dot11,
    Dot11Beacon,
    Dot11Elt,
    Dot11ProbeReq,
    RadioTap,
)
from scapy.packet import Raw
from scapy.utils import RawPcapWriter

__all__ = ["AP", "PHONES", "Frame", "frame_bytes", "write_capture"]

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
