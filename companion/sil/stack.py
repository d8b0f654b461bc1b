"""The processes of one SIL flight: each a child in its own process group, logging to a file.

The console scripts are the ones installed next to the running interpreter (the environment
`companion sil` runs from), whatever that environment is.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["MOSQUITTO_PATHS", "Child", "Stack", "find_mosquitto", "free_port"]

MOSQUITTO_PATHS = ("/usr/sbin/mosquitto", "/usr/local/sbin/mosquitto")


def free_port(kind: int = socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class Child:
    """A process in its own group, output to a log file."""

    name: str
    args: list[str]
    log_path: Path
    proc: subprocess.Popen[bytes] | None = None
    _fh: Any = None

    def start(self, env: dict[str, str] | None = None, cwd: Path | None = None) -> None:
        self._fh = open(self.log_path, "wb")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(self.args, stdout=self._fh, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, start_new_session=True, cwd=cwd,
                                     env={**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})})

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def stop(self, grace_s: float = 5.0) -> None:
        if self.proc is not None and self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(grace_s)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        elif self.proc is not None:
            # The leader is gone; make sure nothing it started is left in its group.
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(self.proc.pid, signal.SIGKILL)
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def text(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""


def find_mosquitto() -> str | None:
    """The Mosquitto broker's executable, or None when it is not installed."""
    return shutil.which("mosquitto") or next(
        (p for p in MOSQUITTO_PATHS if Path(p).exists()), None)


def _bin(name: str) -> str:
    """A console script of this environment (next to the running interpreter)."""
    here = Path(sys.executable).parent / name
    return str(here) if here.exists() else name


@dataclass
class Stack:
    """The four processes of one SIL flight and their shared endpoints.

    What flies is `policy_path` (a cell policy, or a random-victims policy that companion fly
    flies as the q searcher), `searcher` (a kind, with `policy_path` as its policy if given),
    or both; `victims` (`--victim` values, "[ID@]X,Y" in plan metres) are the truth rf-world
    serves (none: the mission's).
    """

    mission_path: Path
    policy_path: Path | None
    run_dir: Path
    uav: str = "uav1"
    speed: float = 20.0
    personality: str = "px4"
    backend: str = "mavsdk"
    mqtt: bool = True
    fly_args: list[str] = field(default_factory=list)
    world_engine: str = "fast"
    searcher: str | None = None
    victims: tuple[str, ...] = ()
    odometry_drift: float = 0.0
    """fake-autopilot --odometry-drift: % of the distance flown (0: the estimate is the truth)."""
    battery_s: float | None = None
    """fake-autopilot --battery-endurance: sim seconds from full to empty (None: its own)."""
    zenoh_port: int = field(default_factory=free_port)
    pose_port: int = field(default_factory=free_port)
    mavlink_port: int = field(default_factory=lambda: free_port(socket.SOCK_DGRAM))
    mqtt_port: int = field(default_factory=free_port)
    children: list[Child] = field(default_factory=list)
    secure: Any = None
    """`companion.secure.files.SecureFiles` of a `--secure` run (None: plain links)."""
    autopilot: str = "fake-autopilot"
    """What flies: fake-autopilot (started from `commands()`) or ardupilot-sitl (a real SITL,
    `companion.sil.ardupilot`)."""
    pose_from: str | None = None
    """rf-world serve's `--pose-from` (None: the autopilot's Zenoh pose)."""
    companion_link: str | None = None
    """companion fly's `--link` (None: udpin on `mavlink_port`, where fake-autopilot sends)."""
    ground: str | None = None
    """`HOST:PORT` of the ground page (`companion ground`), None: not started."""

    @property
    def zenoh_endpoint(self) -> str:
        """rf-world listens here; the autopilot and the companion connect to it."""
        return f"tcp/127.0.0.1:{self.zenoh_port}"

    @property
    def pose_endpoint(self) -> str:
        """The autopilot also listens here, so that an observer can follow the ground truth
        (Zenoh peers do not relay for each other: an observer connects to both)."""
        return f"tcp/127.0.0.1:{self.pose_port}"

    @property
    def zenoh_endpoints(self) -> list[str]:
        return [self.zenoh_endpoint, self.pose_endpoint]

    def commands(self, mosquitto: str | None) -> dict[str, list[str]]:
        m = str(self.mission_path)
        z = self.zenoh_endpoint
        cmds: dict[str, list[str]] = {}
        if mosquitto and self.mqtt:
            conf = self.run_dir / "mosquitto.conf"
            conf.write_text(f"listener {self.mqtt_port} 127.0.0.1\nallow_anonymous true\n")
            cmds["mosquitto"] = [mosquitto, "-c", str(conf)]
        cmds["rf-world"] = [_bin("rf-world"), "serve", m, "--uav", self.uav,
                            "--zenoh-listen", z, "--engine", self.world_engine,
                            *(f"--victim={v}" for v in self.victims),
                            *(["--pose-from", self.pose_from] if self.pose_from else [])]
        cmds["autopilot"] = [_bin("fake-autopilot"), m, "--personality", self.personality,
                             "--speed", f"{self.speed:g}", "--uav", self.uav,
                             "--link", f"udpout://127.0.0.1:{self.mavlink_port}",
                             "--zenoh-connect", z, "--zenoh-listen", self.pose_endpoint,
                             "--tlog", str(self.run_dir / "autopilot.tlog"),
                             *(["--odometry-drift", f"{self.odometry_drift:g}"]
                               if self.odometry_drift else []),
                             *(["--battery-endurance", f"{self.battery_s:g}"]
                               if self.battery_s is not None else [])]
        what = [*(["--policy", str(self.policy_path)] if self.policy_path else []),
                *(["--searcher", self.searcher] if self.searcher else [])]
        cmds["companion"] = [_bin("companion"), "fly", *what, "--mission", m, "--link",
                             self.companion_link or f"udpin://127.0.0.1:{self.mavlink_port}",
                             "--backend", self.backend, "--uav", self.uav,
                             "--mqtt", f"mqtt://127.0.0.1:{self.mqtt_port}",
                             "--zenoh-connect", z, "--out", str(self.run_dir),
                             "--json", str(self.run_dir / "flight.json"), *self.fly_args]
        if self.ground is not None and "mosquitto" in cmds:
            cmds["ground"] = [_bin("companion"), "ground", m, "--listen", self.ground,
                              "--mqtt", f"mqtt://127.0.0.1:{self.mqtt_port}"]
        if self.secure is not None:
            from companion.secure.stack import secure_commands
            cmds = secure_commands(cmds, self.secure, backend=self.backend)
        return cmds

    def start(self, name: str, args: list[str]) -> Child:
        child = Child(name, args, self.run_dir / f"{name}.log")
        child.start()
        self.children.append(child)
        return child

    def stop_all(self) -> None:
        # The companion first (it may still be landing), then the world around it.
        for child in sorted(self.children, key=lambda c: c.name != "companion"):
            child.stop()
