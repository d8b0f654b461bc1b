"""`rf-receiver`: RSS from a Wi-Fi monitor interface or a capture file, on `sar/<uav>/rf/rss`.

    rf-receiver wifi:IFACE [--mac MAC ...] [--attitude-from mavlink:URL|zenoh]
    rf-receiver pcap:FILE [--realtime|--fast] [--mac MAC ...]
    rf-receiver ble:hci0 [--mac ADDRESS ...]        (BLE advertising: the `ble` extra)

Publishes the payload rf-world publishes, plus `tx_id` (the sender's MAC) and `count` (frames
in the window), one sample per sender per step window. Exit 0 at the end of a capture or on
SIGINT/SIGTERM, 2 on bad input (flags, a file or an interface that cannot be read).
"""

from __future__ import annotations

import argparse
import logging
import math
import signal
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from types import FrameType
from typing import Any

from sar_common.logs import configure_logging, parse_level
from sar_common.zenoh import DEFAULT_UAV, add_zenoh_args, alive_key, open_session, rss_key

__all__ = ["build_parser", "main"]

PROCESS = "rf-receiver"


class UsageError(ValueError):
    """A flag or source that cannot be used: the message names it (exit 2)."""


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rf-receiver", description=__doc__.splitlines()[0])
    p.add_argument("source", help="wifi:IFACE (a monitor-mode interface, needs root or "
                                  "CAP_NET_RAW), pcap:FILE (a radiotap capture, pcap or "
                                  "pcapng) or ble:ADAPTER (BLE advertising through BlueZ, "
                                  "e.g. ble:hci0; the optional extra uav-rf-sar[ble])")
    pace = p.add_mutually_exclusive_group()
    pace.add_argument("--realtime", dest="fast", action="store_false", default=False,
                      help="pcap: replay at the capture's own pace (default)")
    pace.add_argument("--fast", dest="fast", action="store_true",
                      help="pcap: replay as fast as it reads; `t` is the capture's clock")
    p.add_argument("--uav", default=DEFAULT_UAV, help="drone id in the Zenoh keys")
    f = p.add_argument_group("frames")
    f.add_argument("--mac", action="append", default=[], metavar="MAC",
                   help="a phone to follow (repeatable); default: every sender not ignored")
    f.add_argument("--ignore", action="append", default=[], metavar="MAC",
                   help="a sender never followed (repeatable): the vehicle's radios, the "
                        "building's access points")
    f.add_argument("--radiotap-antenna", type=int, default=None, metavar="N",
                   help="keep only frames whose radiotap Antenna is N (default: every frame, "
                        "power of radiotap's first dBm_AntSignal)")
    f.add_argument("--offset-db", type=float, default=0.0,
                   help="this adapter's calibration, added to every power (dB)")
    r = p.add_argument_group("readings")
    r.add_argument("--window-s", type=float, default=0.5,
                   help="step window: one reading (median, count) per sender per window (s)")
    r.add_argument("--forget-s", type=float, default=30.0,
                   help="a sender not on --mac, unheard this long, gets no more readings (s)")
    r.add_argument("--antenna", choices=("omni", "directional"), default="omni",
                   help="the receiving antenna's pattern, as the payload's `antenna`")
    r.add_argument("--frequency-hz", type=float, default=2.437e9,
                   help="carrier when radiotap names no channel (Hz)")
    v = p.add_argument_group("vehicle")
    v.add_argument("--attitude-from", default="none", metavar="SOURCE",
                   help="heading and clock of each reading: none (--heading-deg, the capture's "
                        "clock), zenoh (the pose key sar/<uav>/sim/pose) or mavlink:URL (the "
                        "autopilot's ATTITUDE, e.g. mavlink:udpin://0.0.0.0:14551)")
    v.add_argument("--heading-deg", type=float, default=0.0,
                   help="with --attitude-from none: the heading of every reading (deg)")
    v.add_argument("--heading-stale-s", type=float, default=1.0,
                   help="a heading older than this tags no reading: they are dropped (wall s)")
    v.add_argument("--mavlink-signing-key", metavar="FILE",
                   help="with --attitude-from mavlink: MAVLink 2 signing key (32 bytes)")
    p.add_argument("--wait-subscriber-s", type=float, default=0.0,
                   help="wait up to this long for a subscriber before the first frame (s)")
    p.add_argument("--log-level", default="INFO", help="DEBUG, INFO, WARNING")
    add_zenoh_args(p)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        level = parse_level(args.log_level)
    except ValueError as exc:
        print(f"rf-receiver: --log-level: {exc}", flush=True)
        return 2
    configure_logging(PROCESS, level)
    log = logging.getLogger("rf_receiver")
    try:
        config, kind, where = _config(args)
        mav = _mavlink_source(args)
    except UsageError as exc:
        print(f"rf-receiver: {exc}", flush=True)
        return 2
    # Imported once the flags are good: scapy takes seconds to import on a busy machine.
    from rf_receiver.sources import SourceError
    stop = threading.Event()

    def on_signal(signum: int, _frame: FrameType | None) -> None:
        stop.set()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    from rf_receiver.sources import FileStats, capture_file, monitor_interface
    file_stats = FileStats()
    try:
        events: Iterator[Any]
        if kind == "pcap":
            events = capture_file(Path(where), paced=not args.fast, stop=stop, stats=file_stats)
        elif kind == "wifi":
            events = monitor_interface(where, stop=stop)
        else:
            from rf_receiver.ble import ble_adapter
            events = ble_adapter(where, stop=stop)
    except SourceError as exc:
        print(f"rf-receiver: {exc}", flush=True)
        return 2
    try:
        session = open_session(args)
    except Exception as exc:  # zenoh raises its own ZError for bad endpoints
        print(f"rf-receiver: cannot open the Zenoh session: {exc}", flush=True)
        return 2
    try:
        return _serve(args, session, config, events, mav, stop, file_stats, log)
    finally:
        session.close()


def _serve(args: argparse.Namespace, session: Any, config: Any, events: Iterator[Any],
           mav: Any, stop: threading.Event, file_stats: Any, log: logging.Logger) -> int:
    import zenoh

    from rf_receiver import heading as vehicle
    from rf_receiver.service import DROP_MEANING, ReceiverStats, receive
    from rf_receiver.sources import SourceError

    heading = None
    if args.attitude_from == "zenoh":
        heading = vehicle.from_pose_key(session, args.uav, logger=log,
                                        stale_s=args.heading_stale_s)
    elif mav is not None:
        try:
            heading = vehicle.from_mavlink(mav[0], logger=log, signing=mav[1],
                                           stale_s=args.heading_stale_s)
        except OSError as exc:
            print(f"rf-receiver: --attitude-from mavlink:{mav[0]}: cannot open: {exc}",
                  flush=True)
            return 2
    # A replay must not lose samples to a full queue; live, a stale sample is better dropped.
    congestion = zenoh.CongestionControl.BLOCK if args.source.startswith("pcap:") \
        else zenoh.CongestionControl.DROP
    pub = session.declare_publisher(rss_key(args.uav), congestion_control=congestion)
    token = session.liveliness().declare_token(alive_key(args.uav, PROCESS))
    stats = ReceiverStats()
    code = 0
    try:
        if args.wait_subscriber_s > 0:
            deadline = time.monotonic() + args.wait_subscriber_s
            while not pub.matching_status.matching and time.monotonic() < deadline:
                if stop.wait(0.02):
                    break
        log.info("rf-receiver: %s -> %s (window %g s, %s, offset %+g dB, heading from %s)",
                 args.source, rss_key(args.uav), config.window_s,
                 ", ".join(sorted(config.rules.macs)) or "every sender not ignored",
                 config.rules.offset_db, heading.source if heading else "--heading-deg")
        try:
            receive(events, config=config, publish=lambda s: pub.put(s.to_json()),
                    logger=log, heading=heading, stats=stats)
        except SourceError as exc:
            log.error("%s: stopped; the readings before it were published", exc)
            code = 1
        if file_stats.trailing_bytes:
            log.warning("%s: %d bytes after the last whole record (the file was cut short): "
                        "ignored", args.source, file_stats.trailing_bytes)
    finally:
        if heading is not None:
            heading.close()
        token.undeclare()
        pub.undeclare()
    drops = ", ".join(f"{n} {DROP_MEANING[k].split(' (')[0]}" for k, n in stats.dropped.items())
    log.info("done: %d frames, %d kept, %d samples published (%d null), %d untagged, %d out of "
             "order; dropped: %s", stats.frames, stats.heard, stats.published, stats.null,
             stats.untagged, stats.late, drops or "none")
    return code


def _config(args: argparse.Namespace) -> tuple[Any, str, str]:
    """The receiver's config, the source kind and where; UsageError naming the flag."""
    from rf_receiver.config import FrameRules, ReceiverConfig, normalise_mac

    kind, _, where = args.source.partition(":")
    if kind not in ("wifi", "pcap", "ble") or not where:
        raise UsageError(f"source: expected wifi:IFACE, pcap:FILE or ble:ADAPTER, got "
                         f"{args.source!r}")
    if kind != "pcap" and args.fast:
        raise UsageError("--fast replays a capture: only with pcap:FILE")
    if kind == "ble" and args.radiotap_antenna is not None:
        raise UsageError("--radiotap-antenna is for Wi-Fi frames, not ble:")
    try:
        macs = frozenset(normalise_mac(m) for m in args.mac)
        ignore = frozenset(normalise_mac(m) for m in args.ignore)
    except ValueError as exc:
        raise UsageError(f"--mac/--ignore: {exc}") from None
    for name in ("window_s", "forget_s", "frequency_hz", "heading_stale_s"):
        value = getattr(args, name)
        if not (math.isfinite(value) and value > 0):
            raise UsageError(f"--{name.replace('_', '-')} must be > 0, got {value:g}")
    for name in ("offset_db", "heading_deg", "wait_subscriber_s"):
        if not math.isfinite(getattr(args, name)):
            raise UsageError(f"--{name.replace('_', '-')} must be finite")
    if args.forget_s < args.window_s:
        raise UsageError(f"--forget-s {args.forget_s:g} is shorter than --window-s "
                         f"{args.window_s:g}")
    try:
        rules = FrameRules(macs=macs, ignore=ignore, antenna=args.radiotap_antenna,
                           offset_db=args.offset_db)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    config = ReceiverConfig(window_s=args.window_s, rules=rules, antenna=args.antenna,
                            frequency_hz=args.frequency_hz, heading_deg=args.heading_deg,
                            vehicle_clock=not args.fast, forget_s=args.forget_s)
    return config, kind, where


def _mavlink_source(args: argparse.Namespace) -> tuple[Any, Any] | None:
    """(link URL, signing key or None) of `--attitude-from mavlink:URL`; UsageError."""
    from sar_common.mav.links import LinkUrl, LinkUrlError
    from sar_common.mav.signing import SigningKey, SigningKeyError

    source = args.attitude_from
    if source in ("none", "zenoh"):
        if args.mavlink_signing_key:
            raise UsageError("--mavlink-signing-key needs --attitude-from mavlink:URL")
        return None
    kind, _, url = source.partition(":")
    if kind != "mavlink" or not url:
        raise UsageError(f"--attitude-from: expected none, zenoh or mavlink:URL, got {source!r}")
    try:
        link = LinkUrl.parse(url)
    except LinkUrlError as exc:
        raise UsageError(f"--attitude-from mavlink:{url}: {exc.problem}") from exc
    try:
        key = SigningKey.load(args.mavlink_signing_key) if args.mavlink_signing_key else None
    except SigningKeyError as exc:
        raise UsageError(f"--mavlink-signing-key {exc.path}: {exc.problem}") from exc
    return link, key


if __name__ == "__main__":
    raise SystemExit(main())
