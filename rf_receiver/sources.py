"""Where frames come from: a capture file (pcap or pcapng) or a monitor-mode interface.

Both yield `Captured` frames (capture time, scapy packet) and, while waiting, `Tick`s of the
capture clock, so that windows close on time through a silence. A file is replayed as fast as
it reads (`paced=False`) or at its own pace; an interface is read live. What cannot be used is
refused at the start with a `SourceError` naming the file or interface and the cause (the CLI
exits 2); a damaged frame later on is handed on and counted by the reader (`frames.Drop`).
"""

from __future__ import annotations

import select
import socket
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import scapy.layers.dot11  # noqa: F401  (binds link type 127 and ARPHRD 803 to RadioTap)
from scapy.error import Scapy_Exception
from scapy.layers.dot11 import RadioTap
from scapy.packet import Raw
from scapy.utils import PcapReader

__all__ = ["Captured", "FileStats", "SourceError", "Tick", "capture_file", "dissect",
           "monitor_interface"]

DLT_IEEE802_11_RADIO = 127     # pcap link type of radiotap + 802.11
ARPHRD_IEEE80211_RADIOTAP = 803  # a Linux interface in monitor mode
ETH_P_ALL = 0x0003
TICK_S = 0.05


class SourceError(Exception):
    """A capture file or interface that cannot be read: `source` and `problem`."""

    def __init__(self, source: str, problem: str) -> None:
        self.source = source
        self.problem = problem
        super().__init__(f"{source}: {problem}")


@dataclass(frozen=True)
class Captured:
    """One frame: capture time (s, the capture's clock) and its scapy packet."""

    t: float
    packet: Any


@dataclass(frozen=True)
class Tick:
    """The capture clock reached `t` with no frame."""

    t: float


@dataclass
class FileStats:
    """What the file held besides frames."""

    trailing_bytes: int = 0
    """Bytes after the last whole record: the file was cut in a record header."""


def capture_file(path: Path, *, paced: bool, stop: threading.Event,
                 stats: FileStats | None = None) -> Iterator[Captured | Tick]:
    """The frames of a radiotap capture; `paced`: at the capture's own pace (wall clock).

    Raises `SourceError` before the first frame when the file is missing, not a capture, or
    not radiotap (a capture taken on a managed interface has Ethernet headers, no power)."""
    name = f"pcap:{path}"
    try:
        reader = PcapReader(str(path))
    except FileNotFoundError:
        raise SourceError(name, "no such file") from None
    except PermissionError:
        raise SourceError(name, "permission denied reading it") from None
    except IsADirectoryError:
        raise SourceError(name, "is a directory, not a capture file") from None
    except (Scapy_Exception, OSError, EOFError) as exc:
        raise SourceError(name, f"not a pcap or pcapng capture ({exc})") from None
    linktype = getattr(reader, "linktype", DLT_IEEE802_11_RADIO)  # pcapng: per interface
    if linktype != DLT_IEEE802_11_RADIO:
        reader.close()
        raise SourceError(name, f"link type {linktype} is not radiotap + 802.11 "
                                f"({DLT_IEEE802_11_RADIO}): capture on a monitor-mode interface")
    return _replay(reader, name, path, paced=paced, stop=stop, stats=stats or FileStats())


def _replay(reader: Any, name: str, path: Path, *, paced: bool, stop: threading.Event,
            stats: FileStats) -> Iterator[Captured | Tick]:
    with reader:
        first: float | None = None
        wall0 = time.monotonic()
        end_of_records = _position(reader)
        while not stop.is_set():
            try:
                packet = reader.read_packet()
            except EOFError:
                break
            except (Scapy_Exception, OSError, ValueError) as exc:
                raise SourceError(name, f"unreadable record after the frames read ({exc})"
                                  ) from None
            end_of_records = _position(reader)
            t = float(packet.time)
            if first is None:
                first = t
            if paced:
                yield from _wait_until(wall0 + (t - first), first, wall0, stop)
            yield Captured(t, packet)
        try:
            size = path.stat().st_size
        except OSError:
            size = 0
        if end_of_records is not None and not stop.is_set():
            stats.trailing_bytes = max(0, size - end_of_records)


def _position(reader: Any) -> int | None:
    """Where the reader is in the file (None for a compressed or unusual file object)."""
    try:
        return int(reader.f.tell())
    except (AttributeError, OSError, ValueError):
        return None


def _wait_until(due_mono: float, first: float, wall0: float,
                stop: threading.Event) -> Iterator[Tick]:
    while (now := time.monotonic()) < due_mono and not stop.is_set():
        stop.wait(min(TICK_S, due_mono - now))
        yield Tick(first + (time.monotonic() - wall0))


def monitor_interface(iface: str, *, stop: threading.Event) -> Iterator[Captured | Tick]:
    """Live frames of a monitor-mode interface; capture time is this machine's clock (s).

    Raises `SourceError` at once when the interface does not exist, is not in monitor mode,
    or raw sockets are not allowed (root or CAP_NET_RAW)."""
    name = f"wifi:{iface}"
    sys_type = Path("/sys/class/net") / iface / "type"
    if not iface or "/" in iface or not sys_type.exists():
        raise SourceError(name, "no such network interface (see `iw dev`)")
    try:
        sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(ETH_P_ALL))
    except PermissionError:
        raise SourceError(name, "raw sockets need root or the CAP_NET_RAW capability (run "
                                "as root, or `setcap cap_net_raw+ep` on the Python "
                                "interpreter)") from None
    try:
        kind = int(sys_type.read_text().strip())
        if kind != ARPHRD_IEEE80211_RADIOTAP:
            raise SourceError(name, f"not in monitor mode (link type {kind}, monitor is "
                                    f"{ARPHRD_IEEE80211_RADIOTAP}): `iw dev {iface} set type "
                                    "monitor` with the interface down, or `airmon-ng start "
                                    f"{iface}`")
        sock.bind((iface, ETH_P_ALL))
    except OSError as exc:
        sock.close()
        raise SourceError(name, f"cannot listen on it: {exc}") from None
    except SourceError:
        sock.close()
        raise
    return _live(sock, name, stop)


def _live(sock: socket.socket, name: str, stop: threading.Event) -> Iterator[Captured | Tick]:
    with sock:
        while not stop.is_set():
            if not select.select([sock], [], [], TICK_S)[0]:
                yield Tick(time.time())
                continue
            try:
                data = sock.recv(65535)
            except OSError as exc:
                raise SourceError(name, f"reading stopped: {exc}") from None
            yield Captured(time.time(), dissect(data))


def dissect(data: bytes) -> Any:
    """Radiotap + 802.11 bytes as scapy layers; bytes scapy cannot dissect become one Raw
    layer (as scapy's own file readers do), so a damaged frame is a drop, not a crash."""
    try:
        return RadioTap(data)
    except Exception:  # scapy raises struct.error, IndexError, ... on damaged bytes
        return Raw(data)

