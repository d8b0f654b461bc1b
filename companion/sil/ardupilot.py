"""A real ArduCopter SITL in place of `fake-autopilot`, for `companion sil --ardupilot-sitl`.

`SitlBinary` checks the binary and its parameter file before anything starts; `ArduPilotSitl`
runs it from a temporary working directory (it writes `eeprom.bin` and logs there) on a free
instance `-I N` with SERIAL0 as a TCP server that does not wait for a client (`--serial0
tcp:0`), and stops it. `SitlTelemetry` is our own client on SERIAL0: it records the link to a
.tlog, waits for the EKF (LOCAL_POSITION_NED flows only once EKF3 uses GPS, about 40 s after
boot) and keeps the flown path in the plan frame, from which the summary counts the crossings
of the plan's walls (the SITL does not know them). rf-world's pose link takes SERIAL1 and the
companion SERIAL2 (`SitlPorts`).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import socket
import struct
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from companion.sil.stack import Child, Stack

__all__ = ["DEFAULT_HOME", "ArduPilotSitl", "SitlBinary", "SitlError", "SitlPorts", "SitlRun",
           "SitlTelemetry", "free_instance"]

DEFAULT_HOME = "-35.363261,149.165230,584,0"
"""lat, lon (deg), altitude (m), heading (deg): ArduPilot's test field, facing north, so that
the local NED frame's north is the plan's +y (docs/DESIGN.md section 2)."""
PARAM_FILE = "copter.parm"
SYSID, COMPID = 255, 190  # a ground station's ids: we only listen and ask for one stream
MSG_LOCAL_POSITION_NED = 32
CMD_SET_MESSAGE_INTERVAL = 511
POSITION_HZ = 10.0


class SitlError(Exception):
    """A SITL that cannot be run (bad path or parameter file) or did not come up."""


@dataclass(frozen=True)
class SitlBinary:
    """An ArduCopter SITL executable and the parameter defaults it boots with."""

    path: Path
    defaults: Path

    @classmethod
    def resolve(cls, path: str | os.PathLike[str], defaults: str | os.PathLike[str] | None
                ) -> SitlBinary:
        """Check `path` (an executable file) and `defaults` (a readable file; None:
        `copter.parm` next to the binary); `SitlError` names what is wrong."""
        exe = Path(path).expanduser().resolve()
        if not exe.is_file():
            raise SitlError(f"--ardupilot-sitl {path}: no such file")
        if not os.access(exe, os.X_OK):
            raise SitlError(f"--ardupilot-sitl {path}: not executable (chmod +x, or copy it "
                            "somewhere it may run)")
        if defaults is None:
            parm = exe.parent / PARAM_FILE
            if not parm.is_file():
                raise SitlError(f"--ardupilot-sitl {path}: no {PARAM_FILE} next to it (give "
                                "the parameter defaults with --sitl-defaults)")
        else:
            parm = Path(defaults).expanduser().resolve()
            if not parm.is_file() or not os.access(parm, os.R_OK):
                raise SitlError(f"--sitl-defaults {defaults}: no such readable file")
        return cls(exe, parm)


@dataclass(frozen=True)
class SitlPorts:
    """The TCP ports of SITL instance `-I N` (ArduPilot shifts every port by 10 x N)."""

    instance: int

    @property
    def serial0(self) -> int:
        """Our telemetry client (tlog, EKF wait, flown path)."""
        return 5760 + 10 * self.instance

    @property
    def serial1(self) -> int:
        """rf-world serve's pose link."""
        return 5762 + 10 * self.instance

    @property
    def serial2(self) -> int:
        """companion fly's link."""
        return 5763 + 10 * self.instance

    @property
    def sim_udp(self) -> int:
        """The simulator's own UDP input (RC in)."""
        return 5501 + 10 * self.instance

    def free(self) -> bool:
        """Can every port of this instance be bound now?"""
        wanted = [(p, socket.SOCK_STREAM) for p in (self.serial0, self.serial1, self.serial2)]
        for port, kind in [*wanted, (self.sim_udp, socket.SOCK_DGRAM)]:
            with socket.socket(socket.AF_INET, kind) as s:
                try:
                    s.bind(("0.0.0.0", port))
                except OSError:
                    return False
        return True


def free_instance(first: int = 0, last: int = 63) -> int:
    """The lowest instance number from `first` whose ports are all free; `SitlError`."""
    for n in range(first, last + 1):
        if SitlPorts(n).free():
            return n
    raise SitlError(f"no free SITL instance in -I {first}..{last} (ports 5760 + 10 N busy)")


class SitlTelemetry:
    """Our client on SERIAL0: a .tlog of the link, the EKF wait and the flown path.

    A thread owns the socket; `ready` is set by the first LOCAL_POSITION_NED. Positions are
    turned into the plan frame with `origin_xy` (the mission's `uav.start`, where the SITL
    boots) as the local NED origin: x = x0 + E, y = y0 + N.
    """

    def __init__(self, port: int, *, origin_xy: tuple[float, float], tlog: Path) -> None:
        self.port = port
        self.origin_xy = origin_xy
        self.ready = threading.Event()
        self.texts: list[str] = []
        """STATUSTEXTs of the autopilot, in order."""
        self._poses: list[tuple[float, float, float]] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        from pymavlink.dialects.v20 import ardupilotmega as mavlink  # heavy: on use only

        self._codec = mavlink
        self._mav = mavlink.MAVLink(None, SYSID, COMPID)
        self._parser = mavlink.MAVLink(None)
        self._parser.robust_parsing = True
        self.tlog_path = tlog
        self._tlog = open(tlog, "wb")  # noqa: SIM115 - closed in stop()
        self._sock: socket.socket | None = None
        self._thread = threading.Thread(target=self._main, name="sitl-telemetry", daemon=True)

    def start(self, alive: Callable[[], bool], connect_s: float = 15.0) -> None:
        """Connect to SERIAL0 (retrying while the SITL opens it and is `alive`) and start the
        thread; `SitlError`."""
        deadline = time.monotonic() + connect_s
        while True:
            try:
                self._sock = socket.create_connection(("127.0.0.1", self.port), timeout=1.0)
                break
            except OSError as exc:
                if not alive() or time.monotonic() > deadline:
                    raise SitlError(f"SITL SERIAL0 tcp 127.0.0.1:{self.port}: {exc}") from exc
                time.sleep(0.1)
        self._sock.settimeout(0.2)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(5)
        if self._sock is not None:
            self._sock.close()
        self._tlog.close()

    def xy(self) -> NDArray[np.float64]:
        """[N, 2] the flown path (plan frame, m), in the autopilot's time order."""
        with self._lock:
            pts = list(self._poses)
        if not pts:
            return np.zeros((0, 2))
        arr = np.array(pts)
        return arr[np.argsort(arr[:, 0], kind="stable")][:, 1:3]

    @property
    def positions(self) -> int:
        with self._lock:
            return len(self._poses)

    def _record(self, frame: bytes) -> None:
        self._tlog.write(struct.pack(">Q", int(time.time() * 1e6)) + frame)

    def _send(self, msg: Any) -> None:
        frame = bytes(msg.pack(self._mav))
        self._record(frame)
        if self._sock is not None:
            with contextlib.suppress(OSError):
                self._sock.sendall(frame)

    def _main(self) -> None:
        mavlink = self._codec
        next_hb = next_req = 0.0
        assert self._sock is not None  # noqa: S101 - start() connected it
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_hb:
                next_hb = now + 1.0
                self._send(self._mav.heartbeat_encode(
                    mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                    mavlink.MAV_STATE_ACTIVE))
            if now >= next_req and not self.ready.is_set():
                # ACKed at once but honoured only once the EKF has a position: ask again.
                next_req = now + 2.0
                self._send(self._mav.command_long_encode(
                    1, 1, CMD_SET_MESSAGE_INTERVAL, 0, MSG_LOCAL_POSITION_NED,
                    1e6 / POSITION_HZ, 0, 0, 0, 0, 0))
            try:
                data = self._sock.recv(65536)
            except TimeoutError:
                continue
            except OSError:
                return
            if not data:
                return
            for m in self._parser.parse_buffer(data) or []:
                self._record(bytes(m.get_msgbuf()))
                self._handle(m)

    def _handle(self, m: Any) -> None:
        if m.get_srcSystem() != 1 or m.get_srcComponent() != 1:
            return
        kind = m.get_type()
        if kind == "LOCAL_POSITION_NED":
            x0, y0 = self.origin_xy
            with self._lock:
                self._poses.append((m.time_boot_ms / 1000.0, x0 + float(m.y), y0 + float(m.x)))
            self.ready.set()
        elif kind == "STATUSTEXT":
            self.texts.append(str(m.text))


class ArduPilotSitl:
    """One SITL process from a temporary working directory; `start()`, then `stop()`."""

    def __init__(self, binary: SitlBinary, *, log_path: Path, home: str = DEFAULT_HOME,
                 instance: int | None = None, speedup: float = 1.0) -> None:
        """`speedup`: the SITL's `--speedup` (simulated seconds per wall second; 1: real
        time)."""
        self.binary = binary
        self.home = home
        self.speedup = speedup
        self.log_path = log_path
        self.ports = SitlPorts(free_instance() if instance is None else instance)
        self.child: Child | None = None
        self.workdir: Path | None = None

    def argv(self) -> list[str]:
        return [str(self.binary.path), "-w", "--model", "+", "--defaults",
                str(self.binary.defaults), "-I", str(self.ports.instance), "--home", self.home,
                "--speedup", f"{self.speedup:g}", "--serial0", "tcp:0"]

    def start(self) -> Child:
        self.workdir = Path(tempfile.mkdtemp(prefix=f"ardupilot-sitl-I{self.ports.instance}-"))
        self.child = Child("autopilot", self.argv(), self.log_path)
        self.child.start(cwd=self.workdir)
        return self.child

    def stop(self) -> None:
        """SIGTERM to its group (SIGKILL after a grace), then remove its working directory."""
        if self.child is not None:
            self.child.stop()
        if self.workdir is not None:
            shutil.rmtree(self.workdir, ignore_errors=True)
            self.workdir = None


class SitlRun:
    """The SITL side of one `companion sil --ardupilot-sitl` run: the ports it gives the stack,
    the start up to EKF readiness, and the clean stop."""

    def __init__(self, binary: SitlBinary, stack: Stack, *, origin_xy: tuple[float, float],
                 home: str = DEFAULT_HOME, ekf_timeout_s: float = 150.0,
                 say: Callable[[str], None] = print) -> None:
        self.binary = binary
        self.stack = stack
        self.sitl = ArduPilotSitl(binary, log_path=stack.run_dir / "autopilot.log", home=home,
                                  speedup=stack.speed)
        ports = self.sitl.ports
        stack.autopilot = "ardupilot-sitl"
        stack.pose_from = f"mavlink:tcp:127.0.0.1:{ports.serial1}"
        stack.companion_link = f"tcp:127.0.0.1:{ports.serial2}"
        self.telemetry = SitlTelemetry(ports.serial0, origin_xy=origin_xy,
                                       tlog=stack.run_dir / "autopilot.tlog")
        self.ekf_timeout_s = ekf_timeout_s
        self.ekf_s: float | None = None
        """Seconds from the SITL's start to its first LOCAL_POSITION_NED."""
        self._say = say

    def start_autopilot(self) -> Child:
        """Start the SITL and return once its EKF gives a local position; RuntimeError."""
        p = self.sitl.ports
        t0 = time.monotonic()
        child = self.sitl.start()
        self.stack.children.append(child)
        self._say(f"  ArduCopter SITL {self.binary.path} -I {p.instance} (SERIAL0 tcp "
                  f"{p.serial0}: tlog; SERIAL1 {p.serial1}: rf-world; SERIAL2 {p.serial2}: "
                  f"companion), working directory {self.sitl.workdir}")
        try:
            self.telemetry.start(alive=child.alive)
        except SitlError as exc:
            raise RuntimeError(f"{exc}; log {child.log_path}:\n{child.text()[-2000:]}") from exc
        self._say("  waiting for the SITL's EKF (LOCAL_POSITION_NED flows once EKF3 uses GPS, "
                  "about 40 s after boot) ...")
        while not self.telemetry.ready.wait(0.2):
            if not child.alive():
                raise RuntimeError(f"the SITL exited; log {child.log_path}:\n"
                                   f"{child.text()[-2000:]}")
            if time.monotonic() - t0 > self.ekf_timeout_s:
                raise RuntimeError(f"no LOCAL_POSITION_NED from the SITL after "
                                   f"{self.ekf_timeout_s:g} s; see {child.log_path} and "
                                   f"{self.telemetry.tlog_path}")
        self.ekf_s = time.monotonic() - t0
        self._say(f"  EKF ready after {self.ekf_s:.0f} s: the SITL gives a local position")
        return child

    def close(self) -> None:
        """Stop our telemetry client (closing the .tlog) and the SITL (if still running)."""
        self.telemetry.stop()
        self.sitl.stop()
