"""Ground-truth pose on Zenoh (`sar/<uav>/sim/pose`) and the liveliness token."""

from __future__ import annotations

import contextlib
import logging
from pathlib import Path
from typing import Any

__all__ = ["PosePublisher"]

PROCESS = "fake-autopilot"


class PosePublisher:
    """Publishes `sar_common.zenoh.Pose` samples; a no-op if Zenoh cannot be opened."""

    def __init__(self, uav: str, connect: tuple[str, ...], listen: tuple[str, ...],
                 log: logging.Logger, config_file: Path | None = None) -> None:
        self._log = log
        self._session: Any = None
        self._pub: Any = None
        self._token: Any = None
        self._seq = 0
        try:
            import zenoh

            from sar_common.zenoh import Pose, alive_key, pose_key, zenoh_config

            self._pose_cls = Pose
            self._session = zenoh.open(zenoh_config(list(connect), list(listen),
                                                    config_file=config_file))
            self._pub = self._session.declare_publisher(pose_key(uav))
            self._token = self._session.liveliness().declare_token(alive_key(uav, PROCESS))
            self.key = pose_key(uav)
        except Exception as exc:  # noqa: BLE001 - Zenoh trouble must not stop the autopilot
            log.warning("zenoh disabled: %s", exc)
            self.close()

    @property
    def active(self) -> bool:
        return self._pub is not None

    def publish(self, t_sim: float, x: float, y: float, z: float, heading_deg: float) -> None:
        """One pose sample (plan frame, metres, degrees clockwise from north)."""
        if self._pub is None:
            return
        pose = self._pose_cls(t=round(t_sim, 4), seq=self._seq, x=x, y=y, z=z,
                              heading_deg=heading_deg)
        self._seq += 1
        try:
            self._pub.put(pose.to_json())
        except Exception as exc:  # noqa: BLE001
            self._log.warning("zenoh put failed: %s", exc)

    def close(self) -> None:
        for obj in (self._token, self._pub):
            if obj is not None:
                with contextlib.suppress(Exception):
                    obj.undeclare()
        if self._session is not None:
            with contextlib.suppress(Exception):
                self._session.close()
        self._session = self._pub = self._token = None
