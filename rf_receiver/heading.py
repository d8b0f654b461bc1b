"""The vehicle's heading and clock that each reading is tagged with.

From the autopilot over MAVLink (ATTITUDE, through `sar_common.mav.pose_reader`, the reader
rf-world's `--pose-from mavlink:` uses) or from the pose key `sar/<uav>/sim/pose` (what
fake-autopilot publishes in the loop). Either way the newest value is kept with the moment it
arrived. A reading is stamped with the newest heading and its time on the vehicle's clock, so
the companion sees readings on the autopilot's clock and knows which came after an arrival.
A heading older than `stale_s` (wall s: the link is gone) tags nothing.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from sar_common.mav.links import LinkUrl
from sar_common.mav.pose_reader import Attitude, MavlinkPose
from sar_common.mav.signing import SigningKey
from sar_common.zenoh import PayloadError, Pose, pose_key

__all__ = ["Tag", "VehicleHeading", "from_mavlink", "from_pose_key"]


@dataclass(frozen=True)
class Tag:
    """The vehicle's clock now (s, its time since boot) and its heading (deg from north)."""

    t: float
    heading_deg: float


class VehicleHeading:
    """The newest heading of the vehicle; `offer` on any thread, `now` on any other."""

    def __init__(self, source: str, *, hint: Callable[[], str] | None = None,
                 stale_s: float = 1.0) -> None:
        self.source = source
        self.stale_s = stale_s
        self.hint = hint
        """Why nothing has come yet (the MAVLink reader's diagnosis), for the warning."""
        self.received = 0
        self.malformed = 0
        self._lock = threading.Lock()
        self._latest: tuple[float, float, float] | None = None
        self._closers: list[Callable[[], None]] = []

    def offer(self, t: float, heading_deg: float) -> None:
        with self._lock:
            self._latest = (t, heading_deg % 360.0, time.monotonic())
            self.received += 1

    def now(self) -> Tag | None:
        """The tag for a reading published now; None before the first heading or when the
        newest is older than `stale_s`."""
        with self._lock:
            latest = self._latest
        if latest is None or time.monotonic() - latest[2] > self.stale_s:
            return None
        return Tag(t=latest[0], heading_deg=latest[1])

    def waiting_hint(self) -> str:
        """Why `now` gives no tag."""
        with self._lock:
            latest = self._latest
        if latest is not None:
            return (f"the newest heading came {time.monotonic() - latest[2]:.1f} s ago "
                    f"(stale after {self.stale_s:g} s): is the link to the vehicle up?")
        return self.hint() if self.hint is not None else "nothing received yet"

    def on_close(self, closer: Callable[[], None]) -> None:
        self._closers.append(closer)

    def close(self) -> None:
        for closer in reversed(self._closers):
            closer()
        self._closers.clear()


def from_mavlink(url: LinkUrl, *, logger: logging.Logger, signing: SigningKey | None = None,
                 stale_s: float = 1.0) -> VehicleHeading:
    """Follow the autopilot's ATTITUDE on `url` (started here; OSError if it cannot open)."""
    heading = VehicleHeading(f"MAVLink {url} (ATTITUDE)", stale_s=stale_s)

    def on_attitude(a: Attitude) -> None:
        heading.offer(a.t, a.heading_deg)

    reader = MavlinkPose(url, on_attitude=on_attitude, logger=logger, signing=signing)
    heading.hint = reader.waiting_hint
    reader.start()
    heading.on_close(reader.stop)
    return heading


def from_pose_key(session: Any, uav: str, *, logger: logging.Logger,
                  stale_s: float = 1.0) -> VehicleHeading:
    """Follow `sar/<uav>/sim/pose` on Zenoh; a malformed pose is logged and dropped."""
    key = pose_key(uav)
    heading = VehicleHeading(key, stale_s=stale_s, hint=lambda: (
        f"is fake-autopilot (or a pose publisher) running with --uav {uav} and matching "
        "--zenoh endpoints?"))

    def on_pose(sample: Any) -> None:
        try:
            pose = Pose.from_json(sample.payload.to_bytes(), key=str(sample.key_expr))
        except PayloadError as exc:
            heading.malformed += 1
            logger.warning("dropped a malformed pose: %s", exc)
            return
        heading.offer(pose.t, pose.heading_deg)

    sub = session.declare_subscriber(key, on_pose)
    heading.on_close(sub.undeclare)
    return heading
