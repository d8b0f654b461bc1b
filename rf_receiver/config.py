"""The receiver's configuration: which frames count, the adapter's calibration, the window and
how readings are tagged. No scapy here: flags are checked before the frame library loads."""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Literal

__all__ = ["FrameRules", "ReceiverConfig", "normalise_mac"]

MAC_RE = re.compile(r"^[0-9a-f]{2}(:[0-9a-f]{2}){5}$")


def normalise_mac(text: str) -> str:
    """`AA-BB-CC-00-00-01` or `aa:bb:cc:00:00:01` -> `aa:bb:cc:00:00:01`; ValueError."""
    mac = text.strip().lower().replace("-", ":")
    if not MAC_RE.match(mac):
        raise ValueError(f"not a MAC address (aa:bb:cc:dd:ee:ff): {text!r}")
    return mac


@dataclass(frozen=True)
class FrameRules:
    """Which frames count, and the adapter's calibration."""

    macs: frozenset[str] = frozenset()
    """Senders to keep; empty: every sender not in `ignore`."""
    ignore: frozenset[str] = frozenset()
    """Senders never kept (the vehicle's own radios, the building's access points)."""
    antenna: int | None = None
    """Keep only frames whose radiotap Antenna field is this; None: every frame."""
    offset_db: float = 0.0
    """Added to every dBm_AntSignal: this adapter's calibration against a reference (dB)."""

    def __post_init__(self) -> None:
        both = self.macs & self.ignore
        if both:
            raise ValueError(f"a MAC both kept and ignored: {', '.join(sorted(both))}")
        if self.antenna is not None and not 0 <= self.antenna <= 255:
            raise ValueError(f"antenna index must be 0..255, got {self.antenna}")


@dataclass(frozen=True)
class ReceiverConfig:
    """What the receiver publishes and how each reading is tagged."""

    window_s: float = 0.5
    """Step window (capture s): one reading per sender per window."""
    rules: FrameRules = FrameRules()
    """Which frames count; calibration offset."""
    antenna: Literal["omni", "directional"] = "omni"
    """The receiving antenna's pattern, as the payload's `antenna`."""
    frequency_hz: float = 2.437e9
    """Carrier when radiotap carries no channel (Hz)."""
    heading_deg: float = 0.0
    """Heading of every reading when no vehicle source is given (deg from north)."""
    vehicle_clock: bool = True
    """Stamp `t` with the vehicle's clock (live, real-time replay); else the capture's."""
    forget_s: float = 30.0
    """A sender not on --mac and not heard for this long gets no more (null) readings."""
