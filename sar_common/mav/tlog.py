"""MAVLink telemetry logs (`.tlog`), as MAVProxy and QGroundControl write them.

Each frame is preceded by its wall-clock time, an 8-byte big-endian count of microseconds
since the UNIX epoch. `mavlogdump.py`, MAVExplorer and `mavutil.mavlink_connection(path)` read
the file. The writer is thread-safe: MAVSDK hands the companion its frames on its own thread.
"""

from __future__ import annotations

import struct
import threading
import time
from pathlib import Path
from typing import BinaryIO

__all__ = ["TlogWriter"]

_STAMP = struct.Struct(">Q")


class TlogWriter:
    """Appends timestamped raw frames to a new .tlog at `path` (its folder is created)."""

    def __init__(self, path: Path, *, buffer_bytes: int = 1 << 16) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self.frames = 0
        self._lock = threading.Lock()
        self._f: BinaryIO | None = path.open("wb", buffering=buffer_bytes)

    def write(self, frame: bytes, t_wall: float | None = None) -> None:
        """One frame, stamped `t_wall` (UNIX seconds; default now). Ignored once closed."""
        usec = int((time.time() if t_wall is None else t_wall) * 1e6)
        with self._lock:
            if self._f is not None:
                self._f.write(_STAMP.pack(usec) + frame)
                self.frames += 1

    def flush(self) -> None:
        with self._lock:
            if self._f is not None:
                self._f.flush()

    def close(self) -> None:
        with self._lock:
            if self._f is not None:
                self._f.close()
                self._f = None
