"""Watching a SIL flight from outside: the ground truth on Zenoh, and the companion's progress.

`PoseWatcher` follows the autopilot's ground-truth pose (to count wall penetrations
independently of the autopilot) and the processes' liveliness; `FlightProgress` shows the
search's progress from the companion's flight log.
"""

from __future__ import annotations

import contextlib
import json
import threading
import time
from pathlib import Path
from typing import Any, TextIO

import numpy as np

__all__ = ["FlightProgress", "PoseWatcher", "wall_penetrations"]


def wall_penetrations(mission: Any, xy: np.ndarray) -> int:
    """Consecutive ground-truth positions (plan frame, [N, 2]) whose segment crosses a wall."""
    from rf_world.geometry import FloorPlanGeometry

    if len(xy) < 2:
        return 0
    geo = FloorPlanGeometry(mission.floorplan)
    a, b = xy[:-1], xy[1:]
    length = np.linalg.norm(b - a, axis=1)
    moving = length > 1e-6
    if not moving.any():
        return 0
    go = geo.travel_many(a[moving], b[moving], 1e-3)
    return int(np.count_nonzero(go < length[moving] - 1e-6))


class PoseWatcher:
    """Ground truth from Zenoh: every pose, and the liveliness of the processes."""

    def __init__(self, endpoints: list[str], uav: str, config_file: Path | None = None) -> None:
        import zenoh

        from sar_common.zenoh import Pose, alive_key, pose_key, zenoh_config

        self._pose_cls = Pose
        self.session = zenoh.open(zenoh_config(connect=endpoints, config_file=config_file))
        self.poses: list[tuple[float, float, float]] = []
        self.alive: set[str] = set()
        self._lock = threading.Lock()
        self._sub = self.session.declare_subscriber(pose_key(uav), self._on_pose)
        self._live = self.session.liveliness().declare_subscriber(
            alive_key(uav, "*"), self._on_alive, history=True)

    def _on_pose(self, sample: Any) -> None:
        try:
            p = self._pose_cls.from_json(sample.payload.to_bytes())
        except ValueError:
            return
        with self._lock:
            self.poses.append((p.t, p.x, p.y))

    def _on_alive(self, sample: Any) -> None:
        import zenoh

        name = str(sample.key_expr).rsplit("/", 1)[-1]
        with self._lock:
            if sample.kind == zenoh.SampleKind.PUT:
                self.alive.add(name)
            else:
                self.alive.discard(name)

    def xy(self) -> np.ndarray:
        with self._lock:
            pts = list(self.poses)
        if not pts:
            return np.zeros((0, 2))
        arr = np.array(pts)
        return arr[np.argsort(arr[:, 0], kind="stable")][:, 1:3]

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self.session.close()


class FlightProgress:
    """Live progress from the companion's flight log (JSON lines)."""

    def __init__(self, run_dir: Path, out: TextIO) -> None:
        self.run_dir = run_dir
        self.out = out
        self.tty = out.isatty()
        self._fh: Any = None
        self._pending = ""
        self.t0 = time.monotonic()
        self.last_step: dict[str, Any] | None = None

    def poll(self) -> None:
        if self._fh is None:
            found = sorted(self.run_dir.glob("*/flight.jsonl"))
            if not found:
                return
            self._fh = open(found[-1], encoding="utf-8")  # noqa: SIM115 - closed in close()
        while True:
            chunk = self._fh.readline()
            if not chunk:
                return
            self._pending += chunk
            if not self._pending.endswith("\n"):
                return
            line, self._pending = self._pending, ""
            try:
                rec = json.loads(line)
            except ValueError:
                continue
            self._show(rec)

    def _show(self, rec: dict[str, Any]) -> None:
        t = time.monotonic() - self.t0
        kind = rec.get("kind")
        if kind == "step":
            self.last_step = rec
            rss = rec.get("rss_dbm")
            level = "no signal " if rss is None else f"{rss:7.2f} dBm"
            text = (f"[{t:6.1f} s] step {rec['step']:4d}  cell {tuple(rec['cell'])}  "
                    f"{rec['action']:>2}  RSS {level}  {rec['outcome']}")
            if self.tty:
                self.out.write("\r" + text.ljust(78))
            elif rec["step"] % 10 == 0 or rec["outcome"] != "arrived":
                self.out.write(text + "\n")
        elif kind in ("status", "event"):
            what = rec.get("state") or rec.get("event")
            extra = rec.get("reason", "")
            if self.tty:
                self.out.write("\n")
            self.out.write(f"[{t:6.1f} s] {kind} {what} {extra}".rstrip() + "\n")
        self.out.flush()

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
