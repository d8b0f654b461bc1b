"""802.11 frames to what the receiver heard: sender, received power, channel, through scapy.

Scapy's radiotap and 802.11 layers read the frame: no byte offsets are written here. A frame
counts when it comes from a station (a phone): management frames other than an access point's
(beacons, probe and association responses) and data frames not sent from the distribution
system. Its power is radiotap's `dBm_AntSignal` of the first namespace (Linux puts the combined
signal of all chains there; scapy leaves the per-chain namespaces undecoded), plus the
adapter's calibration offset. Everything else is a named `Drop`, counted by the caller.
A BLE advertisement (`Advert`, from `ble.py`) goes through the same sender and calibration
rules.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Any

from scapy.layers.dot11 import Dot11, RadioTap

from rf_receiver.config import FrameRules

__all__ = ["Advert", "Drop", "Heard", "read_frame"]

# 802.11 frame types and the management subtypes only an access point sends.
TYPE_MANAGEMENT, TYPE_DATA = 0, 2
AP_MANAGEMENT_SUBTYPES = frozenset({1, 3, 5, 8})  # assoc resp, reassoc resp, probe resp, beacon


class Drop(StrEnum):
    """Why a frame gave no reading."""

    NOT_80211 = "not_80211"          # no radiotap + 802.11 layers (truncated or corrupt frame)
    NO_POWER = "no_power"            # radiotap without dBm_AntSignal
    BAD_FCS = "bad_fcs"              # the adapter flagged a failed frame check sequence
    NOT_A_STATION = "not_a_station"  # control frames, an access point's frames
    FILTERED = "filtered"            # not on --mac, or on --ignore
    OTHER_ANTENNA = "other_antenna"  # --antenna N and the frame names another antenna


@dataclass(frozen=True)
class Heard:
    """One frame heard: capture time (s), sender MAC, power (dBm, calibrated), channel (Hz)."""

    t: float
    tx_id: str
    dbm: float
    frequency_hz: float | None


@dataclass(frozen=True)
class Advert:
    """One BLE advertisement as BlueZ reports it: the advertiser's address and RSSI (dBm)."""

    address: str
    rssi_dbm: float


def read_frame(packet: Any, t: float, rules: FrameRules) -> Heard | Drop:
    """What one captured frame (a scapy packet whose first layer is RadioTap, or a BLE
    `Advert`) tells."""
    if isinstance(packet, Advert):
        return _kept(t, packet.address.lower(), float(packet.rssi_dbm), None, rules)
    if not isinstance(packet, RadioTap) or Dot11 not in packet:
        return Drop.NOT_80211
    present = packet.present
    if not present or not present.dBm_AntSignal or packet.dBm_AntSignal is None:
        return Drop.NO_POWER
    if present.Flags and packet.Flags is not None and packet.Flags.badFCS:
        return Drop.BAD_FCS
    dot11 = packet[Dot11]
    if not _from_a_station(dot11) or dot11.addr2 is None:
        return Drop.NOT_A_STATION
    if rules.antenna is not None and not (present.Antenna and packet.Antenna == rules.antenna):
        return Drop.OTHER_ANTENNA
    frequency = float(packet.ChannelFrequency) * 1e6 \
        if present.Channel and packet.ChannelFrequency else None
    return _kept(t, str(dot11.addr2).lower(), float(packet.dBm_AntSignal), frequency, rules)


def _kept(t: float, sender: str, dbm: float, frequency_hz: float | None,
          rules: FrameRules) -> Heard | Drop:
    """The sender rules (--mac, --ignore) and the calibration, for every source."""
    if sender in rules.ignore or (rules.macs and sender not in rules.macs):
        return Drop.FILTERED
    return Heard(t=t, tx_id=sender, dbm=dbm + rules.offset_db, frequency_hz=frequency_hz)


def _from_a_station(dot11: Any) -> bool:
    if dot11.type == TYPE_MANAGEMENT:
        return int(dot11.subtype) not in AP_MANAGEMENT_SUBTYPES
    if dot11.type == TYPE_DATA:
        return not (dot11.FCfield.from_DS and not dot11.FCfield.to_DS)
    return False
