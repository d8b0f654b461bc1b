"""The flight tests' support: a real Mosquitto, processes, an MQTT recorder, a whole stack.

Ports, waiting and the console scripts come from `testkit` (shared by every test area).
"""

from __future__ import annotations

import asyncio
import contextlib
import getpass
import json
import os
import shutil
import signal
import socket
import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import aiomqtt
from testkit import PY, REPO, console_script, free_port, wait_until

__all__ = ["FLY_NO_RF_WORLD", "FP1", "FP2", "MOSQUITTO", "FlightStack", "Mosquitto",
           "MqttRecorder", "Proc", "VehicleObserver", "mosquitto", "read_flight_log"]

MOSQUITTO = shutil.which("mosquitto") or "/usr/sbin/mosquitto"
FP1 = REPO / "missions" / "floorplan1.yaml"
FP2 = REPO / "missions" / "floorplan2.yaml"


def read_flight_log(path: Path) -> list[dict[str, Any]]:
    """The complete records of a flight log (JSON lines) written so far."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError:
        return []
    records = []
    for line in text.splitlines(keepends=True):
        if line.endswith("\n"):  # the last one may still be being written
            records.append(json.loads(line))
    return records


def port_open(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.2)
        return s.connect_ex(("127.0.0.1", port)) == 0


class Mosquitto:
    """A real broker on a port of our own; stop and start it again on the same port."""

    def __init__(self, port: int | None = None) -> None:
        import tempfile
        self.port = port or free_port()
        self.proc: subprocess.Popen[bytes] | None = None
        # Persistence, so that a durable subscriber's session (and the messages queued for it)
        # survive a restart, as on a real ground station broker.
        self.dir = Path(tempfile.mkdtemp(prefix="mosq-"))
        self.conf = self.dir / "mosquitto.conf"
        self.conf.write_text(f"listener {self.port} 127.0.0.1\nallow_anonymous true\n"
                             f"persistence true\npersistence_location {self.dir}/\n"
                             f"user {getpass.getuser()}\n")

    @property
    def url(self) -> str:
        return f"mqtt://127.0.0.1:{self.port}"

    def start(self) -> None:
        self.proc = subprocess.Popen([MOSQUITTO, "-c", str(self.conf)],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        wait_until(lambda: port_open(self.port), 10, f"mosquitto on {self.port}")

    def stop(self) -> None:
        if self.proc is not None:
            self.proc.terminate()
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
            self.proc = None
        wait_until(lambda: not port_open(self.port), 5, f"mosquitto on {self.port} to close")


@contextlib.contextmanager
def mosquitto() -> Iterator[Mosquitto]:
    broker = Mosquitto()
    broker.start()
    try:
        yield broker
    finally:
        broker.stop()


class Proc:
    """A child process in its own process group, its output kept in a file."""

    def __init__(self, args: list[str], log: Path, env: dict[str, str] | None = None) -> None:
        self.args = args
        self.log_path = log
        self._log = open(log, "wb")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(args, stdout=self._log, stderr=subprocess.STDOUT,
                                     cwd=REPO, start_new_session=True,
                                     env={**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})})

    def text(self) -> str:
        return self.log_path.read_text(errors="replace")

    def wait(self, timeout_s: float) -> int:
        try:
            return self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired as exc:
            raise AssertionError(f"{self.args[:4]} still running after {timeout_s} s; "
                                 f"log tail:\n{self.text()[-3000:]}") from exc

    def stop(self, sig: int = signal.SIGTERM) -> None:
        if self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, sig)
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        self._log.close()


class MqttRecorder:
    """A separate MQTT subscriber, in a thread of its own, recording every message.

    A durable session (fixed client id, clean_session False, QoS 1) on a broker with
    persistence: what is published while it reconnects is kept for it. It iterates the message
    stream without timeouts (a cancelled `anext` could drop a message just received) and is
    stopped by cancelling its task.
    """

    def __init__(self, url_port: int, topic: str) -> None:
        import threading
        import uuid
        self.port = url_port
        self.identifier = f"recorder-{uuid.uuid4().hex[:8]}"
        self.topic = topic
        self.messages: list[tuple[str, dict[str, Any] | str]] = []
        self._thread = threading.Thread(target=self._main, daemon=True)
        self._loop: asyncio.AbstractEventLoop | None = None
        self._task: asyncio.Task[None] | None = None
        self.subscribed = False

    def __enter__(self) -> MqttRecorder:
        self._thread.start()
        wait_until(lambda: self.subscribed, 10, "the MQTT recorder to subscribe")
        return self

    def __exit__(self, *exc: object) -> None:
        if self._loop is not None and self._task is not None:
            self._loop.call_soon_threadsafe(self._task.cancel)
        self._thread.join(5)

    def _main(self) -> None:
        with contextlib.suppress(asyncio.CancelledError):
            asyncio.run(self._run())

    async def _run(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._task = asyncio.current_task()
        while True:
            try:
                async with aiomqtt.Client("127.0.0.1", self.port, keepalive=5,
                                          identifier=self.identifier,
                                          clean_session=False) as client:
                    await client.subscribe(self.topic, qos=1)
                    self.subscribed = True
                    async for msg in client.messages:
                        raw = msg.payload if isinstance(msg.payload, bytes) else b""
                        try:
                            body: dict[str, Any] | str = json.loads(raw)
                        except ValueError:
                            body = raw.decode(errors="replace")
                        self.messages.append((str(msg.topic), body))
            except aiomqtt.MqttError:
                await asyncio.sleep(0.1)

    def events(self, kind: str | None = None) -> list[dict[str, Any]]:
        out = [b for t, b in self.messages if t.endswith("/events") and isinstance(b, dict)]
        return [b for b in out if kind is None or b.get("event") == kind]


# -- a whole SIL stack under the test's control ---------------------------------------------------

# `companion fly` with rf_world made unimportable: the flight proves it never needs it.
FLY_NO_RF_WORLD = [PY, "-c", "import sys; sys.modules['rf_world'] = None; "
                   "from companion.cli import main; sys.exit(main(sys.argv[1:]))", "fly"]


class FlightStack:
    """Mosquitto, rf-world serve, fake-autopilot and companion fly, each a process of its own.

    Ports are fresh per stack; the companion also listens on a Zenoh endpoint of its own so a
    test can inject samples to it; a `PoseWatcher` follows the ground truth.
    """

    def __init__(self, tmp: Path, *, mission: Path, policy: Path | None, personality: str,
                 backend: str, speed: float = 20.0, fly_args: tuple[str, ...] = (),
                 uav: str | None = None, ap_args: tuple[str, ...] = (),
                 signing_key: Path | None = None, rf_args: tuple[str, ...] = (),
                 fly_env: dict[str, str] | None = None,
                 before_fly: Any = None) -> None:
        """`policy` None: `fly_args` name a searcher (`--searcher ...`), and companion fly runs
        with rf_world importable (a searcher knows the plan); `fly_env` is added to its
        environment, `rf_args` to rf-world serve's command line (`--victim X,Y`);
        `before_fly(stack)` runs once the broker, rf-world and the autopilot are up, before
        companion fly starts."""
        import uuid
        self.tmp = tmp
        self.mission = mission
        self.policy = policy
        self.personality = personality
        self.backend = backend
        self.speed = speed
        self.fly_args = list(fly_args)
        self.ap_args = list(ap_args)
        self.rf_args = list(rf_args)
        self.fly_env = fly_env
        self.before_fly = before_fly
        self.signing = ["--signing-key", str(signing_key)] if signing_key else []
        self.uav = uav or f"u{uuid.uuid4().hex[:6]}"
        self.z_rf = free_port()
        self.z_ap = free_port()
        self.z_fly = free_port()
        self.mav = free_port(socket.SOCK_DGRAM)
        self.broker = Mosquitto()
        self.rf: Proc | None = None
        self.ap: Proc | None = None
        self.fly: Proc | None = None
        self.watcher: Any = None
        self.recorder: MqttRecorder | None = None
        self.out = tmp / "out"
        self._n = 0

    def _log(self, name: str) -> Path:
        self._n += 1
        return self.tmp / f"{self._n:02d}-{name}.log"

    @property
    def endpoints(self) -> list[str]:
        return [f"tcp/127.0.0.1:{p}" for p in (self.z_rf, self.z_ap, self.z_fly)]

    def start_rf(self) -> Proc:
        self.rf = Proc([console_script("rf-world"), "serve", str(self.mission),
                        "--uav", self.uav, "--zenoh-listen", f"tcp/127.0.0.1:{self.z_rf}",
                        "--silence-s", "60", *self.rf_args], self._log("rf-world"))
        return self.rf

    def start_ap(self) -> Proc:
        self.ap = Proc([console_script("fake-autopilot"), str(self.mission),
                        "--personality", self.personality, "--speed", f"{self.speed:g}",
                        "--uav", self.uav, "--link", f"udpout://127.0.0.1:{self.mav}",
                        "--zenoh-connect", f"tcp/127.0.0.1:{self.z_rf}",
                        "--zenoh-listen", f"tcp/127.0.0.1:{self.z_ap}",
                        "--tlog", str(self.tmp / f"autopilot-{self._n}.tlog"),
                        *self.signing, *self.ap_args],
                       self._log("autopilot"))
        return self.ap

    def fly_cmd(self, *extra: str) -> list[str]:
        what = [*FLY_NO_RF_WORLD, "--policy", str(self.policy)] if self.policy is not None \
            else [console_script("companion"), "fly"]
        return [*what, "--mission", str(self.mission),
                "--link", f"udpin://127.0.0.1:{self.mav}", "--backend", self.backend,
                "--uav", self.uav, "--mqtt", self.broker.url,
                "--zenoh-connect", f"tcp/127.0.0.1:{self.z_rf}",
                "--zenoh-listen", f"tcp/127.0.0.1:{self.z_fly}",
                "--out", str(self.out), "--json", str(self.tmp / "flight.json"),
                *self.signing, *self.fly_args, *extra]

    def __enter__(self) -> FlightStack:
        from companion.sil import PoseWatcher

        self.broker.start()
        self.recorder = MqttRecorder(self.broker.port, f"sar/{self.uav}/#").__enter__()
        self.start_rf()
        self.watcher = PoseWatcher(self.endpoints[:2], self.uav)
        wait_until(lambda: "rf-world" in self.watcher.alive, 60, "rf-world's token")
        self.start_ap()
        wait_until(lambda: "fake-autopilot" in self.watcher.alive, 30, "the autopilot's token")
        if self.before_fly is not None:
            self.before_fly(self)
        self.fly = Proc(self.fly_cmd(), self._log("fly"), env=self.fly_env)
        return self

    def __exit__(self, *exc: object) -> None:
        for p in (self.fly, self.ap, self.rf):
            if p is not None:
                p.stop()
        if self.recorder is not None:
            self.recorder.__exit__()
        if self.watcher is not None:
            self.watcher.close()
        self.broker.stop()

    # -- observations ----------------------------------------------------------------------

    def steps_reported(self) -> int:
        """The highest step count in the MQTT status messages so far."""
        assert self.recorder is not None
        steps = [b.get("steps", 0) for t, b in list(self.recorder.messages)
                 if t.endswith("/status") and isinstance(b, dict)]
        return max([0, *[s for s in steps if isinstance(s, int)]])

    def wait_steps(self, n: int, timeout_s: float = 60) -> None:
        wait_until(lambda: self.steps_reported() >= n, timeout_s, f"step {n} on MQTT")

    def wait_event(self, kind: str, timeout_s: float = 60, **match: Any) -> dict[str, Any]:
        assert self.recorder is not None
        rec = self.recorder

        def found() -> dict[str, Any] | None:
            for e in rec.events(kind):
                if all(e.get(k) == v for k, v in match.items()):
                    return e
            return None
        wait_until(lambda: found() is not None, timeout_s, f"MQTT event {kind} {match}")
        out = found()
        assert out is not None
        return out

    def flight_log(self) -> list[dict[str, Any]]:
        """The companion's flight log so far (`<out>/<uav>-<stamp>/flight.jsonl`)."""
        logs = sorted(self.out.glob("*/flight.jsonl"))
        return read_flight_log(logs[-1]) if logs else []

    def records(self, kind: str, **match: Any) -> list[dict[str, Any]]:
        """Flight-log records of `kind` whose fields equal `match`."""
        return [r for r in self.flight_log()
                if r.get("kind") == kind and all(r.get(k) == v for k, v in match.items())]

    def wait_records(self, kind: str, n: int = 1, timeout_s: float = 60,
                     **match: Any) -> list[dict[str, Any]]:
        """Wait until the flight log holds `n` records of `kind` matching `match`."""
        wait_until(lambda: len(self.records(kind, **match)) >= n, timeout_s,
                   f"{n} flight-log record(s) {kind} {match}", poll_s=0.05)
        return self.records(kind, **match)

    def result(self, timeout_s: float = 120) -> tuple[int, dict[str, Any]]:
        assert self.fly is not None
        code = self.fly.wait(timeout_s)
        try:
            summary = json.loads((self.tmp / "flight.json").read_text())
        except OSError:
            summary = {}
        return code, summary


# -- the autopilot as a ground station sees it ---------------------------------------------------

class VehicleObserver:
    """A ground station (sysid 255) on a link of the autopilot's own (`--link udpin://...`),
    in a thread: the autopilot's state as its HEARTBEAT and EXTENDED_SYS_STATE say it, and a
    way to command it as someone other than the companion.

    `wait_fresh(after)` waits for a heartbeat and a landed state both received after a
    monotonic time, so a test reads what the autopilot says now, not what it said earlier.
    """

    def __init__(self, port: int) -> None:
        import threading
        import time

        from pymavlink.dialects.v20 import ardupilotmega as mav2

        self._mav2 = mav2
        self._time = time
        self.port = port
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.settimeout(0.1)
        self.mav = mav2.MAVLink(None, 255, 190)
        self._parser = mav2.MAVLink(None)
        self._parser.robust_parsing = True
        self.armed: bool | None = None
        self.custom_mode: int | None = None
        self.landed_state: int | None = None
        self.altitude_m: float | None = None
        self.altitude_mono = 0.0
        self.heartbeat_mono = 0.0
        self.landed_mono = 0.0
        self.acks: list[tuple[int, int]] = []
        self.exited_mono = 0.0
        """Set by the test: when the companion exited."""
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> VehicleObserver:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(5)
        self.sock.close()

    def send(self, msg: Any) -> None:
        self.sock.sendto(bytes(msg.pack(self.mav)), ("127.0.0.1", self.port))

    def command(self, command: int, *params: float) -> None:
        p = [*params, *[0.0] * (7 - len(params))]
        self.send(self._mav2.MAVLink_command_long_message(1, 1, command, 0, *p))

    def _run(self) -> None:
        m = self._mav2
        last_hb = 0.0
        while not self._stop.is_set():
            now = self._time.monotonic()
            if now - last_hb > 0.3:
                last_hb = now
                with contextlib.suppress(OSError):
                    self.send(m.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))
                    # ArduPilot streams nothing on a new link until asked.
                    for msg_id in (245, 32):  # EXTENDED_SYS_STATE, LOCAL_POSITION_NED
                        self.command(511, msg_id, 100_000)
            try:
                data = self.sock.recv(65535)
            except (TimeoutError, OSError):
                continue
            for msg in self._parser.parse_buffer(data) or []:
                self._handle(msg)

    def _handle(self, msg: Any) -> None:
        if msg.get_srcSystem() != 1 or msg.get_srcComponent() != 1:
            return
        now = self._time.monotonic()
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            self.armed = bool(msg.base_mode & 128)
            self.custom_mode = msg.custom_mode
            self.heartbeat_mono = now
        elif kind == "EXTENDED_SYS_STATE":
            self.landed_state = msg.landed_state
            self.landed_mono = now
        elif kind == "LOCAL_POSITION_NED":
            self.altitude_m = -msg.z
            self.altitude_mono = now
        elif kind == "COMMAND_ACK" and msg.target_system == 255:
            self.acks.append((msg.command, msg.result))

    def wait_fresh(self, after_mono: float, timeout_s: float = 10.0) -> None:
        wait_until(lambda: self.heartbeat_mono > after_mono and self.landed_mono > after_mono,
                   timeout_s, "a heartbeat and EXTENDED_SYS_STATE from the autopilot")

    @property
    def landed_and_disarmed(self) -> bool:
        return self.armed is False and self.landed_state == 1  # MAV_LANDED_STATE_ON_GROUND
