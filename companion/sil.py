"""`companion sil`: the whole software-in-the-loop stack in one command.

Trains a policy first when none is given (cached by the mission's sha256), then starts, each as
a separate process in its own process group with matching ports and Zenoh endpoints:

    mosquitto (when installed)      MQTT broker on a free port
    rf-world serve MISSION          listens on Zenoh tcp/127.0.0.1:Z
    fake-autopilot MISSION          connects to Z; MAVLink udpout to 127.0.0.1:L
    companion fly --policy Q        connects to Z; MAVLink udpin on L; MQTT to the broker

It follows the ground-truth pose on Zenoh (to count wall penetrations independently of the
autopilot), shows the search's progress from the companion's flight log, prints a summary table
and stops every process it started on success, failure or Ctrl-C (SIGTERM to the group, then
SIGKILL). Exit status: the companion's (0 found, 1 not found or failed), 2 bad input.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any, TextIO

import numpy as np

__all__ = ["PoseWatcher", "Stack", "configure", "policy_for", "run", "wall_penetrations"]

MOSQUITTO_PATHS = ("/usr/sbin/mosquitto", "/usr/local/sbin/mosquitto")


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of `companion sil` (DESIGN section 10)."""
    parser.add_argument("mission", help="mission YAML file")
    parser.add_argument("--policy", help="trained policy (default: train one, cached)")
    parser.add_argument("--speed", type=float, default=20.0,
                        help="simulated time runs K times faster than wall time (default 20)")
    parser.add_argument("--personality", choices=("px4", "ardupilot"), default="px4")
    parser.add_argument("--backend", choices=("mavsdk", "pymavlink"), default="mavsdk")
    parser.add_argument("--json", help="write the figures (DESIGN section 9) as JSON here")
    parser.add_argument("--uav", default="uav1", help="drone id in Zenoh keys and MQTT topics")
    parser.add_argument("--out", default="sil-runs",
                        help="directory for the run's logs, tlogs and plots (default sil-runs)")
    parser.add_argument("--timeout-s", type=float, default=600.0,
                        help="give up on a flight after this many wall seconds")
    parser.add_argument("--cache-dir", help="policy cache (default ~/.cache/uav-rf-sar)")
    parser.add_argument("--no-mqtt", action="store_true", help="do not start a broker")
    parser.add_argument("--secure", action="store_true",
                        help="secure every link: MQTT over TLS with passwords and an ACL, Zenoh "
                             "with mutual TLS and user/password, MAVLink 2 signing (pymavlink "
                             "backend); makes a throwaway CA and secrets in the run directory "
                             "and prints what the ground needs (companion/secure/stack.py)")
    parser.add_argument("--fly-arg", action="append", default=[], metavar="ARG",
                        help="extra argument for companion fly (repeatable), e.g. "
                             "--fly-arg=--samples=3")


# -- pieces usable from tests --------------------------------------------------------------------


def free_port(kind: int = socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def policy_for(mission: Any, policy_path: str | None, cache_dir: Path,
               say: Any = print) -> Path:
    """The policy to fly: the one given (checked against the mission) or a cached training
    (`companion.training.trainer.train` with the mission's settings).

    Raises `PolicyError` for a policy trained for another mission.
    """
    from companion.policy import load_policy, save_policy
    from companion.training.config import TrainConfig
    from companion.training.trainer import expectation_for, train

    expect = expectation_for(mission)
    if policy_path is not None:
        load_policy(policy_path, expect)
        return Path(policy_path)
    config = TrainConfig.from_mission(mission)
    # Keyed by the mission's parsed form, the training settings, the radio model version (the
    # RSS map it trains on) and the training code itself: a change to any of them trains again.
    import companion.training as training_pkg
    from rf_world.radio import MODEL_VERSION
    from sar_common.fingerprint import source_fingerprint

    trainer = source_fingerprint(Path(training_pkg.__file__).parent.glob("*.py"))
    key = hashlib.sha256(json.dumps({"mission": mission.sha256, "train": config.hyper(),
                                     "radio": MODEL_VERSION, "trainer": trainer},
                                    sort_keys=True).encode())
    cached = cache_dir / f"{mission.name}-{key.hexdigest()[:16]}.npz"
    if cached.is_file():
        try:
            load_policy(cached, expect)
            say(f"policy: {cached} (cached for mission {mission.name} "
                f"sha256 {mission.sha256[:12]})")
            return cached
        except Exception as exc:  # noqa: BLE001 - a damaged cache is retrained
            say(f"policy cache {cached} unusable ({exc}); training again")
    say(f"training a policy for {mission.name}: {config.episodes} episodes "
        f"(cached in {cache_dir}) ...")
    t0 = time.perf_counter()
    result = train(config, mission)
    cache_dir.mkdir(parents=True, exist_ok=True)
    save_policy(cached, result.policy)
    say(f"trained in {time.perf_counter() - t0:.1f} s: {cached}")
    return cached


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


@dataclass
class Child:
    """A process in its own group, output to a log file."""

    name: str
    args: list[str]
    log_path: Path
    proc: subprocess.Popen[bytes] | None = None
    _fh: Any = None

    def start(self, env: dict[str, str] | None = None) -> None:
        self._fh = open(self.log_path, "wb")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(self.args, stdout=self._fh, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, start_new_session=True,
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


def _bin(name: str) -> str:
    """A console script of this environment (next to the running interpreter)."""
    here = Path(sys.executable).parent / name
    return str(here) if here.exists() else name


@dataclass
class Stack:
    """The four processes of one SIL flight and their shared endpoints."""

    mission_path: Path
    policy_path: Path
    run_dir: Path
    uav: str = "uav1"
    speed: float = 20.0
    personality: str = "px4"
    backend: str = "mavsdk"
    mqtt: bool = True
    fly_args: list[str] = field(default_factory=list)
    zenoh_port: int = field(default_factory=free_port)
    pose_port: int = field(default_factory=free_port)
    mavlink_port: int = field(default_factory=lambda: free_port(socket.SOCK_DGRAM))
    mqtt_port: int = field(default_factory=free_port)
    children: list[Child] = field(default_factory=list)
    secure: Any = None
    """`companion.secure.files.SecureFiles` of a `--secure` run (None: plain links)."""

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
                            "--zenoh-listen", z]
        cmds["autopilot"] = [_bin("fake-autopilot"), m, "--personality", self.personality,
                             "--speed", f"{self.speed:g}", "--uav", self.uav,
                             "--link", f"udpout://127.0.0.1:{self.mavlink_port}",
                             "--zenoh-connect", z, "--zenoh-listen", self.pose_endpoint,
                             "--tlog", str(self.run_dir / "autopilot.tlog")]
        cmds["companion"] = [_bin("companion"), "fly", "--policy", str(self.policy_path),
                             "--mission", m, "--link", f"udpin://127.0.0.1:{self.mavlink_port}",
                             "--backend", self.backend, "--uav", self.uav,
                             "--mqtt", f"mqtt://127.0.0.1:{self.mqtt_port}",
                             "--zenoh-connect", z, "--out", str(self.run_dir),
                             "--json", str(self.run_dir / "flight.json"), *self.fly_args]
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


class _Progress:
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
            text = (f"[{t:6.1f} s] step {rec['step']:4d}  cell {tuple(rec['cell'])}  "
                    f"{rec['action']:>2}  RSS {rec['rss_dbm']:7.2f} dBm  {rec['outcome']}")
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


# -- the command --------------------------------------------------------------------------------


def run(args: argparse.Namespace) -> int:
    from companion.policy import PolicyError
    from rf_world.errors import MissionError
    from rf_world.mission import load_mission

    try:
        mission = load_mission(args.mission)
    except MissionError as exc:
        print(f"companion sil: {exc}", file=sys.stderr)
        return 2
    if not (math.isfinite(args.speed) and args.speed > 0):
        print("companion sil: --speed must be > 0", file=sys.stderr)
        return 2
    cache = Path(args.cache_dir) if args.cache_dir else \
        Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "uav-rf-sar"
    try:
        policy = policy_for(mission, args.policy, cache)
    except PolicyError as exc:
        print(f"companion sil: {exc}", file=sys.stderr)
        return 2
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    run_dir = Path(args.out) / f"{mission.name}-{args.personality}-{args.backend}-{stamp}"
    run_dir.mkdir(parents=True, exist_ok=True)
    stack = Stack(mission_path=Path(args.mission), policy_path=policy, run_dir=run_dir,
                  uav=args.uav, speed=args.speed, personality=args.personality,
                  backend=args.backend, mqtt=not args.no_mqtt, fly_args=list(args.fly_arg))
    endpoints, observer = stack.zenoh_endpoints, None
    if args.secure:
        from companion.secure.stack import prepare, secure_endpoints
        stack.secure = prepare(run_dir, uav=stack.uav, mqtt_port=stack.mqtt_port)
        endpoints = secure_endpoints(endpoints)
        observer = stack.secure.zenoh_config("observer")

    def on_term(signum: int, _frame: FrameType | None) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, on_term)
    watcher: PoseWatcher | None = None
    code = 1
    try:
        watcher = PoseWatcher(endpoints, stack.uav, observer)
        code, wall_s = _fly(stack, watcher, args.timeout_s)
        stack.stop_all()  # first, so that the autopilot's closing statistics are in its log
        _summary(args, mission, stack, watcher, code, wall_s)
    except KeyboardInterrupt:
        print("\ncompanion sil: interrupted; stopping the stack", file=sys.stderr)
        code = 1
    except RuntimeError as exc:
        print(f"companion sil: {exc}", file=sys.stderr)
        code = 1
    finally:
        stack.stop_all()
        if watcher is not None:
            watcher.close()
        signal.signal(signal.SIGTERM, previous)
    return code


def _fly(stack: Stack, watcher: PoseWatcher, timeout_s: float) -> tuple[int, float]:
    mosquitto = shutil.which("mosquitto") or next(
        (p for p in MOSQUITTO_PATHS if Path(p).exists()), None)
    cmds = stack.commands(mosquitto)
    print(f"companion sil: {stack.mission_path} ({stack.personality} x {stack.backend}, "
          f"speed {stack.speed:g}); run directory {stack.run_dir}")
    print(f"  Zenoh {stack.zenoh_endpoint}, MAVLink udp 127.0.0.1:{stack.mavlink_port}, "
          + (f"MQTT 127.0.0.1:{stack.mqtt_port}" if "mosquitto" in cmds else
             "no MQTT broker (mosquitto not installed or --no-mqtt)"))
    if stack.secure is not None:
        from companion.secure.stack import describe
        print("\n".join(describe(stack.secure, backend=stack.backend,
                                  zenoh_endpoint=stack.zenoh_endpoint)), flush=True)
    if "mosquitto" in cmds:
        stack.start("mosquitto", cmds["mosquitto"])
    rf = stack.start("rf-world", cmds["rf-world"])
    _wait(lambda: "rf-world" in watcher.alive, 60, "rf-world serve", rf)
    ap = stack.start("autopilot", cmds["autopilot"])
    _wait(lambda: "fake-autopilot" in watcher.alive, 30, "fake-autopilot", ap)
    t0 = time.monotonic()
    fly = stack.start("companion", cmds["companion"])
    progress = _Progress(stack.run_dir, sys.stdout)
    try:
        while fly.alive():
            progress.poll()
            for child in (rf, ap):
                if not child.alive():
                    raise RuntimeError(f"{child.name} exited early; see {child.log_path}")
            if time.monotonic() - t0 > timeout_s:
                print(f"companion sil: no result after {timeout_s:g} s; stopping",
                      file=sys.stderr)
                return 1, time.monotonic() - t0
            time.sleep(0.1)
        progress.poll()
    except RuntimeError as exc:
        print(f"companion sil: {exc}", file=sys.stderr)
        return 1, time.monotonic() - t0
    finally:
        progress.close()
    if progress.tty:
        print()
    wall = time.monotonic() - t0
    assert fly.proc is not None  # noqa: S101 - started above
    return int(fly.proc.returncode), wall


def _wait(cond: Any, timeout_s: float, what: str, child: Child) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond():
        if not child.alive():
            raise RuntimeError(f"{what} exited; log {child.log_path}:\n{child.text()[-2000:]}")
        if time.monotonic() > deadline:
            raise RuntimeError(f"{what} not up after {timeout_s:g} s; see {child.log_path}")
        time.sleep(0.02)


def _summary(args: argparse.Namespace, mission: Any, stack: Stack, watcher: PoseWatcher,
             code: int, wall_s: float) -> None:
    from companion.evaluation.metrics import spl
    from companion.training.world import SimWorld

    try:
        flight = json.loads((stack.run_dir / "flight.json").read_text())
    except (OSError, ValueError):
        flight = {"outcome": "failed", "reason": "no flight summary (see companion.log)"}
    xy = watcher.xy()
    pen = wall_penetrations(mission, xy)
    world = SimWorld.build(mission)
    start = world.mission_start
    shortest = float(world.shortest_m[start])
    success = flight.get("outcome") == "found"
    path_m = float(flight.get("path_m", 0.0))
    est = flight.get("estimate_xy")
    vx, vy = mission.victim.position
    err = None if not est else math.hypot(est[0] - vx, est[1] - vy)
    lat = flight.get("latency_ms") or {}
    ap_stats = _autopilot_stats(stack.run_dir / "autopilot.log")
    rows = [
        ("mission", f"{mission.name} ({args.mission})"),
        ("autopilot x backend", f"{stack.personality} x {stack.backend}, speed {stack.speed:g}"),
        ("outcome", f"{flight.get('outcome')} ({flight.get('reason', '')})"),
        ("steps", flight.get("steps")),
        ("path flown", f"{path_m:.2f} m (shortest {shortest:.2f} m, "
                       f"ratio {path_m / shortest:.3f})" if success and shortest > 0 else
         f"{path_m:.2f} m"),
        ("SPL", f"{spl(success, shortest, path_m):.3f}"),
        ("victim estimate", "-" if not est else
         f"({est[0]:.2f}, {est[1]:.2f}) m, {err:.2f} m from the victim at ({vx:g}, {vy:g})"),
        ("RSS at the end", "-" if flight.get("rss_dbm") is None else
         f"{flight['rss_dbm']:.2f} dBm (threshold {flight.get('threshold_dbm', math.nan):.2f})"),
        ("wall blocks", flight.get("wall_blocks")),
        ("wall penetrations", f"{pen} (checked on {len(xy)} ground-truth poses)"),
        ("search time", f"{flight.get('search_wall_s', 0):.1f} s wall, "
                        f"{flight.get('search_sim_s') or 0:.1f} s sim"),
        ("stack wall time", f"{wall_s:.1f} s (companion start to exit)"),
        ("control latency", "-" if not lat else
         f"median {lat['median']:.2f} ms, p99 {lat['p99']:.2f} ms (RSS sample in -> "
         f"setpoint on the wire, n={lat['n']})"),
        ("failsafes", ", ".join(flight.get("failsafes") or []) or "none"),
        ("autopilot", "-" if not ap_stats else
         f"wall hits {ap_stats.get('wall_hits')}, sim {ap_stats.get('sim_s')} s"),
        ("policy", str(stack.policy_path)),
        ("logs", str(stack.run_dir)),
    ]
    width = max(len(k) for k, _ in rows)
    print("\n" + "-" * 78)
    for key, value in rows:
        print(f"{key:<{width}}  {value}")
    print("-" * 78)
    print(f"companion sil: exit {code}")
    if args.json:
        per_start = {
            "method": "q_policy_sil", "start_xy": list(mission.uav.start),
            "success": success, "outcome": flight.get("outcome"),
            "steps": flight.get("steps"), "path_m": path_m, "shortest_m": shortest,
            "ratio": path_m / shortest if success and shortest > 0 else None,
            "spl": spl(success, shortest, path_m), "wall_blocks": flight.get("wall_blocks"),
            "wall_penetrations": pen, "flight_time_s": flight.get("search_sim_s"),
            "compute_s": _decide_s(stack.run_dir), "wall_s": flight.get("search_wall_s"),
            "estimate_xy": est, "estimate_error_m": err, "latency_ms": lat,
            "cells": flight.get("cells"), "failsafes": flight.get("failsafes"),
        }
        out = {"mission": {"name": mission.name, "sha256": mission.sha256},
               "personality": stack.personality, "backend": stack.backend,
               "speed": stack.speed, "per_start": [per_start],
               "summary": {"success_rate": 1.0 if success else 0.0,
                           "mean_ratio": per_start["ratio"], "spl": per_start["spl"],
                           "wall_penetrations": pen},
               "run_dir": str(stack.run_dir), "exit_code": code}
        if stack.secure is not None:
            out["secure"] = stack.secure.ground_info()
        Path(args.json).write_text(json.dumps(out, indent=2))


def _decide_s(run_dir: Path) -> float:
    """Seconds the companion spent deciding (policy steps), from its flight log."""
    total = 0.0
    for log in run_dir.glob("*/flight.jsonl"):
        for line in log.read_text().splitlines():
            with contextlib.suppress(ValueError):
                rec = json.loads(line)
                if rec.get("kind") == "step":
                    total += float(rec.get("decide_ms", 0.0)) / 1e3
    return total


def _autopilot_stats(log: Path) -> dict[str, Any] | None:
    try:
        lines = log.read_text(errors="replace").splitlines()
    except OSError:
        return None
    for line in reversed(lines):
        if "stopped:" in line:
            with contextlib.suppress(ValueError):
                return dict(json.loads(line.split("stopped:", 1)[1]))
    return None
