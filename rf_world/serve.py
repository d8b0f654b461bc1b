"""`rf-world serve`: the emulated RF receiver of one drone (docs/DESIGN.md sections 5 and 10).

Follows the simulated ground truth `sar/<uav>/sim/pose` and answers every pose with one
`sar/<uav>/rf/rss` sample computed at that exact point and heading (not snapped to a cell
centre), with the mission's shadowing field, fading and receiver noise drawn from a generator
seeded by `--seed` (default: the mission's `radio.seed`).

Several victims with ids (`victims:`, or repeated `--victim`): the receiver hears frames, not a
number (`rf_world.frames`). Each pose closes a step, the sim time since the previous pose; the
step publishes one sample per victim, in the mission's order, all with the pose's `t` and
consecutive `seq`, each with `tx_id`, `rss_dbm` the last frame of that phone decoded in the
step (null: not heard), and the emulator's truth `frames_sent` / `frames_lost` (frames of that
phone that ended in the step / of those, lost to collisions). A mission with one victim and no
id is served as before: one sample per pose, no `tx_id`, no frame counters.

It is a thin shell around `rf_world.radio.RadioScene`. Poses arrive on Zenoh's threads; one
worker thread computes on the newest pose only, so a burst of poses never builds a backlog and
the reading published is always for where the drone is now. A malformed pose is dropped and
counted (one log line a second at most); a silent pose topic gets a clear log line. A
liveliness token `sar/<uav>/alive/rf-world` is declared once the model is warm and samples can
flow.
"""

from __future__ import annotations

import argparse
import json
import logging
import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from types import FrameType
from typing import Any

import numpy as np

from rf_world.engines import add_engine_args, engine_settings
from rf_world.errors import EngineError, MissionError
from rf_world.mission import Mission, load_mission
from rf_world.victim_flags import victim_argv, with_victim_flag, with_victim_flags
from sar_common.drops import DropTally
from sar_common.logs import configure_logging, parse_level
from sar_common.zenoh import (
    DEFAULT_UAV,
    PayloadError,
    Pose,
    RssSample,
    add_zenoh_args,
    alive_key,
    open_session,
    pose_key,
    rss_key,
)

__all__ = ["Receiver", "ReceiverStats", "configure", "pose_wait_warning", "run", "victim_argv",
           "with_victim_flag", "with_victim_flags"]

PROCESS = "rf-world"


@dataclass
class ReceiverStats:
    """Counters of one receiver run (poses in, samples out, drops)."""

    poses: int = 0
    malformed: int = 0
    coalesced: int = 0
    published: int = 0
    compute_s: list[float] = field(default_factory=list)
    frames_sent: dict[str, int] = field(default_factory=dict)   # per id, with several victims
    frames_lost: dict[str, int] = field(default_factory=dict)   # per id: lost to collisions


class Receiver:
    """Pose in, RSS out, for one drone; `start()` then `stop()` (or use as a context manager)."""

    def __init__(self, mission: Mission, session: Any, *, uav: str = DEFAULT_UAV,
                 rng: np.random.Generator, logger: logging.Logger,
                 silence_s: float = 3.0, engine: str = "fast", engine_settings: Any = None,
                 cache_dir: Any = None, pose_from_zenoh: bool = True) -> None:
        # Imported here so that `rf-world --help` stays light.
        from rf_world.compiled import compile_mission
        from rf_world.frames import AirParams, phones_of

        self.mission = mission
        self.uav = uav
        # One scene per victim, each the mission with that victim alone (today's maps),
        # compiled once.
        one = mission.one_victim_form
        self.scenes = [compile_mission(mission if one else mission.single_victim(i)).scene()
                       for i in range(len(mission.victims))]
        self.scene = self.scenes[0]
        # The truth: our model at the exact pose, or another engine's grid interpolated there
        # (`rf_world.engines.grid_truth`); shadowing, fading and noise are ours either way.
        self.engine = engine
        self.truths: list[Any] = list(self.scenes)
        if engine != "fast":
            from rf_world.engines.grid_truth import GridTruth
            from rf_world.maps import default_cache_dir

            self.truths = [GridTruth.for_engine(sc, engine, engine_settings,
                                                cache_dir or default_cache_dir())
                           for sc in self.scenes]
        self.truth = self.truths[0]
        self.frames = not one   # per-id frames, else today's one reading per pose
        self.phones = phones_of(mission)
        self.air_params = AirParams.of(mission)
        self._air: Any = None   # rf_world.frames.AirState once the first pose arrived
        self.antenna = mission.uav.receiver.antenna.pattern
        self.frequency_hz = float(mission.victim.frequency_hz)
        self.stats = ReceiverStats()
        self._session = session
        self._rng = rng
        self._log = logger
        self._silence_s = silence_s
        self._lock = threading.Lock()
        self._wake = threading.Condition(self._lock)
        self._pending: Pose | None = None
        self._stopping = False
        self._last_pose_mono: float | None = None
        self._seq = 0
        self._thread = threading.Thread(target=self._work, name="rf-world-receiver", daemon=True)
        self._sub: Any = None
        self._pub: Any = None
        self._token: Any = None
        self._pose_from_zenoh = pose_from_zenoh
        self.pose_source = pose_key(uav) if pose_from_zenoh else "MAVLink"
        """Where poses come from, as the silence warning names it."""
        self.silence_hint: Callable[[], str] | None = None
        """Why no pose arrives, asked when warning (the MAVLink reader's `waiting_hint`)."""
        self.drops = DropTally()
        """Malformed poses by reason, logged in one line a second at most (a flood of them
        must not flood the log)."""

    def warm_up(self) -> None:
        """Evaluate the model once (JIT compilation happens here, not on the first pose)."""
        x0, y0 = self.mission.uav.start
        for truth in self.truths:
            truth.rss_dbm([[x0, y0, self.mission.uav.altitude_m]], [0.0],
                          rng=np.random.default_rng(0))

    def start(self) -> None:
        self.warm_up()
        self._pub = self._session.declare_publisher(rss_key(self.uav))
        if self._pose_from_zenoh:   # else poses come through `offer` (--pose-from mavlink:)
            self._sub = self._session.declare_subscriber(pose_key(self.uav), self._on_pose)
        self._thread.start()
        self._token = self._session.liveliness().declare_token(alive_key(self.uav, PROCESS))
        self._log.info("rf-world serve: mission %s, uav %s: %s -> %s (engine %s, %s receiver, "
                       "%.4g Hz, shadowing %.1f dB, fading %s, noise %.1f dB)", self.mission.name,
                       self.uav, pose_key(self.uav), rss_key(self.uav), self.engine, self.antenna,
                       self.frequency_hz, self.mission.radio.shadowing.sigma_db,
                       self.mission.radio.fading, self.mission.radio.noise_db)
        if self.frames:
            self._log.info("frames of %d phones (%s), capture threshold %.1f dB, noise floor "
                           "%.1f dBm", len(self.phones), ", ".join(
                               f"{p.id} {p.frames_per_s:g}/s x {p.airtime_s * 1e3:g} ms"
                               for p in self.phones),
                           self.air_params.capture_db, self.air_params.noise_dbm)

    def stop(self) -> None:
        with self._lock:
            self._stopping = True
            self._wake.notify_all()
        if self._thread.is_alive():
            self._thread.join(5)
        for entity in (self._token, self._sub, self._pub):
            if entity is not None:
                entity.undeclare()
        self._token = self._sub = self._pub = None

    def __enter__(self) -> Receiver:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # -- Zenoh's thread ----------------------------------------------------------------------

    def _on_pose(self, sample: Any) -> None:
        try:
            pose = Pose.from_json(sample.payload.to_bytes(), key=str(sample.key_expr))
        except PayloadError as exc:
            self.stats.malformed += 1
            self.drops.add(exc.reason, str(exc))  # logged once a second by the worker
            return
        self.offer(pose)

    def offer(self, pose: Pose) -> None:
        """A new pose from any source (any thread): the worker answers the newest one."""
        with self._lock:
            self.stats.poses += 1
            if self._pending is not None:
                self.stats.coalesced += 1
            self._pending = pose
            self._wake.notify()

    # -- the worker --------------------------------------------------------------------------

    def _work(self) -> None:
        started = last_report = time.monotonic()
        warned_at: float | None = None
        while True:
            with self._lock:
                if self._pending is None and not self._stopping:
                    self._wake.wait(timeout=0.5)
                if self._stopping:
                    return
                pose, self._pending = self._pending, None
            now = time.monotonic()
            if now - last_report >= 1.0:
                last_report = now
                report = self.drops.take()
                if report is not None:
                    self._log.warning("%s", report.line("pose"))
            if pose is None:
                since = self._last_pose_mono if self._last_pose_mono is not None else started
                if now - since >= self._silence_s and (
                        warned_at is None or now - warned_at >= self._silence_s):
                    warned_at = now
                    self._log.warning("%s", pose_wait_warning(
                        self.pose_source, now - since, arrived=self._last_pose_mono is not None,
                        uav=self.uav, hint=self.silence_hint))
                continue
            if warned_at is not None:
                self._log.info("poses arriving from %s again", self.pose_source)
                warned_at = None
            self._last_pose_mono = now
            self._publish(pose)

    def _publish(self, pose: Pose) -> None:
        if self.frames:
            self._publish_frames(pose)
            return
        t0 = time.perf_counter()
        rss: float | None = float(self.truth.rss_dbm([[pose.x, pose.y, pose.z]],
                                                     [pose.heading_deg], rng=self._rng)[0])
        if rss is not None and rss < self.mission.uav.receiver.sensitivity_dbm:
            rss = None  # below the receiver's sensitivity: no signal ("rss_dbm": null)
        self._seq += 1
        out = RssSample(t=pose.t, seq=self._seq, rss_dbm=rss, frequency_hz=self.frequency_hz,
                        heading_deg=pose.heading_deg, antenna=self.antenna)
        self._pub.put(out.to_json())
        self.stats.published += 1
        if len(self.stats.compute_s) < 10000:
            self.stats.compute_s.append(time.perf_counter() - t0)

    def _publish_frames(self, pose: Pose) -> None:
        """One step of `rf_world.frames` up to the pose's time: one sample per victim."""
        from rf_world.frames import advance, start_air

        t0 = time.perf_counter()
        pts = [[pose.x, pose.y, pose.z]]
        mean = [float(truth.rss_dbm(pts, [pose.heading_deg], include_random=False)[0]
                      + scene.shadowing_db(pts)[0])
                for truth, scene in zip(self.truths, self.scenes, strict=True)]
        if self._air is None:
            self._air = start_air(self.phones, pose.t, self._rng)
        self._air, step = advance(self._air, self.phones, pose.t, mean, self._rng,
                                  self.air_params)
        for k, phone in enumerate(self.phones):
            rss = step.last_rss_dbm[k]
            self._seq += 1
            out = RssSample(t=pose.t, seq=self._seq,
                            rss_dbm=None if np.isnan(rss) else float(rss),
                            frequency_hz=phone.channel_hz, heading_deg=pose.heading_deg,
                            antenna=self.antenna, tx_id=phone.id)
            sent, lost = int(step.sent[k]), int(step.collided[k])
            payload = {**json.loads(out.to_json()), "frames_sent": sent, "frames_lost": lost}
            self._pub.put(json.dumps(payload).encode())
            self.stats.published += 1
            self.stats.frames_sent[phone.id] = self.stats.frames_sent.get(phone.id, 0) + sent
            self.stats.frames_lost[phone.id] = self.stats.frames_lost.get(phone.id, 0) + lost
        if len(self.stats.compute_s) < 10000:
            self.stats.compute_s.append(time.perf_counter() - t0)


def pose_wait_warning(source: str, waited_s: float, *, arrived: bool, uav: str,
                      hint: Callable[[], str] | None) -> str:
    """The warning when no pose has come for `waited_s`: it names the real source and cause
    (the Zenoh pose topic and fake-autopilot, or the MAVLink reader's own diagnosis)."""
    what = "poses stopped" if arrived else "no pose has arrived"
    why = hint() if hint is not None else (
        f"is fake-autopilot running with --uav {uav} and matching --zenoh endpoints?")
    return f"{what} from {source} for {waited_s:.1f} s: {why}"


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of `rf-world serve`."""
    parser.add_argument("mission", help="mission YAML file")
    parser.add_argument("--uav", default=DEFAULT_UAV, help="drone id in the Zenoh keys")
    parser.add_argument("--victim", metavar="[ID@]X,Y", action="append", default=None,
                        help="a victim's true position, plan metres, with an optional id "
                             "(a MAC address, phone-1, ...); repeatable, one per victim, ids "
                             "phone-1, phone-2, ... where none is given (default: the "
                             "mission's victims; needed when one has no position). Several "
                             "victims are heard as frames, one sample per id per pose")
    parser.add_argument("--seed", type=int, default=None,
                        help="seed of fading and noise (default: the mission's radio.seed)")
    parser.add_argument("--silence-s", type=float, default=3.0,
                        help="log a warning when no pose arrived for this long (wall s)")
    parser.add_argument("--log-level", default="INFO",
                        help="DEBUG, INFO, WARNING: for this project's loggers (libraries stay "
                             "at INFO or quieter)")
    parser.add_argument("--cache-dir", default=None,
                        help="map cache of --engine sionna (default: $SAR_CACHE_DIR or "
                             "~/.cache/uav-rf-sar/maps)")
    add_engine_args(parser)
    parser.add_argument("--pose-from", default="zenoh", metavar="SOURCE",
                        help="where the pose comes from: zenoh (sar/<uav>/sim/pose, default) "
                             "or mavlink:URL, an autopilot's LOCAL_POSITION_NED and ATTITUDE "
                             "(e.g. mavlink:udpin://0.0.0.0:14551, mavlink:tcp:127.0.0.1:5762 "
                             "for ArduPilot SITL, PX4 SITL's udp 14540/14550 forwarded)")
    parser.add_argument("--mavlink-signing-key", metavar="FILE",
                        help="with --pose-from mavlink: MAVLink 2 signing key (32 bytes)")
    add_zenoh_args(parser)


def run(args: argparse.Namespace) -> int:
    """Serve until SIGINT or SIGTERM. 0 on a clean stop, 2 on bad input."""
    try:
        level = parse_level(args.log_level)
    except ValueError as exc:
        print(f"rf-world serve: --log-level: {exc}", flush=True)
        return 2
    configure_logging("rf-world", level)
    log = logging.getLogger("rf_world.serve")
    try:
        mission = with_victim_flags(load_mission(args.mission), args.victim)
    except MissionError as exc:
        print(f"rf-world serve: {exc}", flush=True)
        return 2
    except ValueError as exc:
        print(f"rf-world serve: {exc}", flush=True)
        return 2
    if args.silence_s <= 0:
        print("rf-world serve: --silence-s must be > 0", flush=True)
        return 2
    try:
        settings = engine_settings(args)
        pose_link, pose_key_file = _pose_source(args)
    except (EngineError, ValueError) as exc:
        print(f"rf-world serve: {exc}", flush=True)
        return 2
    seed = mission.radio.seed if args.seed is None else args.seed
    stop = threading.Event()

    def on_signal(signum: int, _frame: FrameType | None) -> None:
        stop.set()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    try:
        session = open_session(args)
    except Exception as exc:  # zenoh raises its own ZError for bad endpoints
        print(f"rf-world serve: cannot open the Zenoh session: {exc}", flush=True)
        return 2
    source = None
    try:
        with Receiver(mission, session, uav=args.uav, rng=np.random.default_rng(seed),
                      logger=log, silence_s=args.silence_s, engine=args.engine,
                      engine_settings=settings, cache_dir=args.cache_dir,
                      pose_from_zenoh=pose_link is None) as receiver:
            if pose_link is not None:
                from sar_common.mav.pose_reader import MavlinkPose
                x0, y0 = mission.uav.start
                source = MavlinkPose(pose_link, origin_xy=(float(x0), float(y0)),
                                     on_pose=receiver.offer, logger=log, signing=pose_key_file)
                receiver.pose_source = f"MAVLink {pose_link}"
                receiver.silence_hint = source.waiting_hint
                try:
                    source.start()
                except OSError as exc:
                    print(f"rf-world serve: --pose-from: cannot open {pose_link}: {exc}",
                          flush=True)
                    return 2
                log.info("pose from MAVLink %s (LOCAL_POSITION_NED + ATTITUDE)", pose_link)
            log.info("ready (seed %d)", seed)
            while not stop.wait(0.5):
                pass
            if source is not None:
                source.stop()
                log.info("MAVLink pose: %s", source.stats)
            s = receiver.stats
            log.info("stopping: %d poses, %d samples published, %d malformed dropped",
                     s.poses, s.published, s.malformed)
            for vid, sent in s.frames_sent.items():
                log.info("frames of %s: %d sent, %d lost to collisions", vid, sent,
                         s.frames_lost.get(vid, 0))
    finally:
        session.close()
    return 0


def _pose_source(args: argparse.Namespace) -> tuple[Any, Any]:
    """(link URL or None for Zenoh, signing key or None) of `--pose-from`; ValueError."""
    from sar_common.mav.links import LinkUrl, LinkUrlError
    from sar_common.mav.signing import SigningKey, SigningKeyError

    source = args.pose_from
    if source == "zenoh":
        if args.mavlink_signing_key:
            raise ValueError("--mavlink-signing-key needs --pose-from mavlink:URL")
        return None, None
    kind, _, url = source.partition(":")
    if kind != "mavlink" or not url:
        raise ValueError(f"--pose-from: expected zenoh or mavlink:URL, got {source!r}")
    try:
        link = LinkUrl.parse(url)
    except LinkUrlError as exc:
        raise ValueError(f"--pose-from mavlink:{url}: {exc.problem}") from exc
    try:
        key = SigningKey.load(args.mavlink_signing_key) if args.mavlink_signing_key else None
    except SigningKeyError as exc:
        raise ValueError(f"--mavlink-signing-key {exc.path}: {exc.problem}") from exc
    return link, key


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="rf-world serve", description=__doc__.splitlines()[0])
    configure(parser)
    return run(parser.parse_args(victim_argv(sys.argv[1:] if argv is None else argv)))


if __name__ == "__main__":
    raise SystemExit(main())
