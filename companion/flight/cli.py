"""`companion fly`: fly the search on a vehicle. MAVLink and the Zenoh RSS topic are all it sees.

Exit status: 0 the victim was found (several phones: the searcher's last declaration, every
phone heard found), 1 the search failed or was aborted (or the autopilot could not be reached),
2 bad input (the message names the file, key or flag).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import logging
import math
import signal
import sys
import time
from pathlib import Path

from companion.flight.flyer import FlownSearcher, what_flies
from companion.flight.link import BACKENDS, SIGNING_UNSUPPORTED, open_link
from companion.flight.mavwire import LinkUrl
from companion.flight.mission_file import FlightMission, MissionFileError
from companion.flight.mqtt import BrokerUrl, Reporter
from companion.flight.mqtt_auth import MqttAuth, add_mqtt_auth_args, mqtt_auth
from companion.flight.rss import RssInput
from companion.flight.runner import Flight, FlightOptions, FlightResult
from companion.policy import PolicyError
from companion.search.kinds import SEARCHER_KINDS
from sar_common.logs import configure_logging
from sar_common.mav.signing import SigningKey, SigningKeyError
from sar_common.zenoh import DEFAULT_UAV, add_zenoh_args, open_session, rss_key
from sar_common.zenoh_security import load_config_file

__all__ = ["configure", "run"]

DEFAULT_LINK = "udpin://0.0.0.0:14540"


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of `companion fly` (docs/DESIGN.md section 10)."""
    what = parser.add_argument_group("what flies (one of)")
    what.add_argument("--policy", help="trained policy: a cell policy (q.npz, trained for the "
                                       "mission's victim), or one trained over random victims "
                                       "(g.npz, meta victims: random), flown as the q searcher "
                                       "(needs --mission)")
    what.add_argument("--searcher", metavar="KIND",
                      help="search for a victim nobody knows: "
                           f"{', '.join(SEARCHER_KINDS)} (descent: the measured best without a "
                           "learned table; q: --policy g.npz) or MODULE:FUNCTION returning a "
                           "Searcher for the mission; needs the mission (the plan it searches, "
                           "victim not read)")
    parser.add_argument("mission_file", nargs="?", metavar="MISSION",
                        help="mission YAML: altitude, limits, walls for the plot, the plan a "
                             "searcher searches; a cell policy must have been trained for it "
                             "(its victim.position, if any, is never read)")
    parser.add_argument("--mission", help="the same as MISSION (the older form)")
    parser.add_argument("--link", default=DEFAULT_LINK,
                        help=f"MAVLink link to the autopilot (default {DEFAULT_LINK})")
    parser.add_argument("--backend", choices=BACKENDS, default="mavsdk",
                        help="MAVLink library (default mavsdk)")
    parser.add_argument("--signing-key", metavar="FILE",
                        help="MAVLink 2 signing with the 32-byte secret in FILE (raw or 64 hex "
                             "digits): sign what we send, drop what the vehicle sends unsigned, "
                             "wrongly signed or replayed (pymavlink backend only)")
    parser.add_argument("--mqtt", default="mqtt://127.0.0.1:1883",
                        help="MQTT broker of the ground station: mqtt://[USER@]HOST[:PORT] or, "
                             "over TLS, mqtts://USER@HOST[:8883] (default "
                             "mqtt://127.0.0.1:1883)")
    add_mqtt_auth_args(parser)
    parser.add_argument("--uav", default=DEFAULT_UAV, help="drone id in Zenoh keys and MQTT")
    parser.add_argument("--out", default="flights",
                        help="directory for the flight log, tlog and trajectory PNG")
    parser.add_argument("--json", help="write the flight summary as JSON here")
    g = parser.add_argument_group("search (defaults: the mission's, else these)")
    g.add_argument("--altitude-m", type=float, help="search altitude (default 1.5 m)")
    g.add_argument("--max-steps", type=int, help="step budget (default 500)")
    g.add_argument("--samples", type=int, help="RSS samples averaged per step (default 1)")
    g.add_argument("--on-found", choices=("hover", "land", "rtl"), help="default land")
    g.add_argument("--seed", type=int, default=0, help="seed of the random wall replacement")
    f = parser.add_argument_group("failsafes (wall-clock seconds)")
    d = FlightOptions()
    f.add_argument("--connect-timeout-s", type=float, default=d.connect_timeout_s)
    f.add_argument("--rss-timeout-s", type=float, default=d.rss_timeout_s,
                   help="no fresh RSS this long: hold")
    f.add_argument("--rss-land-s", type=float, default=d.rss_land_s,
                   help="still none this long after: land")
    f.add_argument("--rss-future-s", type=float, default=d.rss_future_s,
                   help="refuse RSS stamped more than this after the autopilot's clock")
    f.add_argument("--link-timeout-s", type=float, default=d.link_timeout_s,
                   help="no heartbeat this long: link lost")
    f.add_argument("--link-resume-s", type=float, default=d.link_resume_s,
                   help="link back within this long: resume, else land when back")
    f.add_argument("--hover-s", type=float, default=d.hover_s,
                   help="on-found hover: hover this long, then land")
    f.add_argument("--move-timeout-s", type=float, default=d.move_timeout_s,
                   help="a move that neither arrives nor stops this long fails the flight")
    f.add_argument("--prepare-timeout-s", type=float, default=d.prepare_timeout_s,
                   help="health, arming, the climb and the switch to position control, each")
    f.add_argument("--battery-reserve-pct", type=float, default=d.battery_reserve_pct,
                   metavar="PCT",
                   help="charge to land at home with: the search returns home along the "
                        "known moves once the battery left above PCT only just covers the way "
                        f"(default {d.battery_reserve_pct:g}; 0: never)")
    parser.add_argument("-v", "--verbose", action="store_true",
                        help="DEBUG logging for this project's loggers (libraries stay at INFO)")
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="warnings and the summary only (no progress line per step)")
    add_zenoh_args(parser)


def _options(args: argparse.Namespace, mission: FlightMission | None) -> FlightOptions:
    def pick(flag: object, from_mission: object, default: object) -> object:
        if flag is not None:
            return flag
        return from_mission if mission is not None else default

    o = FlightOptions(
        altitude_m=float(pick(args.altitude_m, mission and mission.altitude_m, 1.5)),  # type: ignore[arg-type]
        max_steps=int(pick(args.max_steps, mission and mission.max_steps, 500)),  # type: ignore[call-overload]
        samples_per_step=int(pick(args.samples, mission and mission.samples_per_step, 1)),  # type: ignore[call-overload]
        on_found=pick(args.on_found, mission and mission.on_found, "land"),  # type: ignore[arg-type]
        seed=args.seed, connect_timeout_s=args.connect_timeout_s,
        rss_timeout_s=args.rss_timeout_s, rss_land_s=args.rss_land_s,
        rss_future_s=args.rss_future_s,
        link_timeout_s=args.link_timeout_s, link_resume_s=args.link_resume_s,
        hover_s=args.hover_s, move_timeout_s=args.move_timeout_s,
        prepare_timeout_s=args.prepare_timeout_s,
        speed_mps=mission.speed_mps if mission is not None else 1.0,
        battery_reserve_pct=args.battery_reserve_pct)
    checks = [("--altitude-m", o.altitude_m > 0), ("--max-steps", o.max_steps > 0),
              ("--samples", o.samples_per_step > 0)]
    for name in ("connect_timeout_s", "rss_timeout_s", "rss_land_s", "link_timeout_s",
                 "link_resume_s", "move_timeout_s", "prepare_timeout_s", "rss_future_s"):
        checks.append(("--" + name.replace("_", "-"), getattr(o, name) > 0))
    for flag, ok in checks:
        if not ok:
            raise ValueError(f"{flag}: must be > 0")
    if not (math.isfinite(o.battery_reserve_pct) and o.battery_reserve_pct < 100):
        raise ValueError(f"--battery-reserve-pct {o.battery_reserve_pct:g}: must be a "
                         "percentage below 100 (0 or less: no low-battery return)")
    if not o.speed_mps > 0:
        raise ValueError(f"uav.speed_mps {o.speed_mps:g}: must be > 0")
    return o


def _mission_arg(args: argparse.Namespace) -> str | None:
    """MISSION or --mission (both: the same file); ValueError for two different ones."""
    given = [m for m in (args.mission_file, args.mission) if m is not None]
    if len(given) == 2 and Path(given[0]).resolve() != Path(given[1]).resolve():
        raise ValueError(f"two missions given: MISSION {given[0]} and --mission {given[1]}")
    return given[0] if given else None


def run(args: argparse.Namespace) -> int:
    configure_logging("companion", logging.DEBUG if args.verbose else
                      logging.WARNING if args.quiet else logging.INFO)
    log = logging.getLogger("companion.fly")
    try:
        args.mission = _mission_arg(args)
        mission = FlightMission.load(args.mission) if args.mission else None
        flyer = what_flies(policy=args.policy, searcher=args.searcher,
                           mission_path=args.mission, mission=mission)
        options = _options(args, mission)
        broker = BrokerUrl.parse(args.mqtt)
        auth = mqtt_auth(args, broker)
        LinkUrl.parse(args.link)
        signing = SigningKey.load(args.signing_key) if args.signing_key else None
        if args.zenoh_config:
            load_config_file(args.zenoh_config)
        if signing is not None and args.backend in SIGNING_UNSUPPORTED:
            raise ValueError(f"--signing-key: {SIGNING_UNSUPPORTED[args.backend]}")
    except (PolicyError, MissionFileError, SigningKeyError, ValueError) as exc:
        print(f"companion fly: {exc}", file=sys.stderr)
        return 2
    log.debug("flight options: %s", options)
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    out = Path(args.out) / f"{args.uav}-{stamp}"
    out.mkdir(parents=True, exist_ok=True)
    try:
        result, signing_refused = asyncio.run(
            _fly(args, flyer, mission, options, broker, auth, out, log, signing))
    except OSError as exc:
        print(f"companion fly: {exc}", file=sys.stderr)
        return 2
    except asyncio.CancelledError:
        print("companion fly: stopped by a signal", file=sys.stderr)
        return 1
    _report(result, log)
    if args.json:
        summary = result.summary()
        if signing is not None:
            summary["signing_refused"] = signing_refused
        Path(args.json).write_text(json.dumps(summary, indent=2))
    return result.exit_code


async def _fly(args: argparse.Namespace, flyer: FlownSearcher, mission: FlightMission | None,
               options: FlightOptions, broker: BrokerUrl, auth: MqttAuth, out: Path,
               log: logging.Logger, signing: SigningKey | None
               ) -> tuple[FlightResult, dict[str, int]]:
    """Fly; the result and the vehicle's frames the signing check dropped, by reason."""
    link = open_link(args.backend, args.link, logger=log, tlog=out / "link.tlog",
                     signing=signing)
    session = open_session(args)
    rss = RssInput(session, rss_key(args.uav), loop=asyncio.get_running_loop(), logger=log)
    rss.start()
    log.info("companion fly: %s, backend %s, link %s, RSS %s, MQTT %s; log in %s",
             flyer.label, args.backend, args.link, rss_key(args.uav), broker, out)
    loop = asyncio.get_running_loop()
    main_task = asyncio.current_task()
    try:
        async with Reporter(url=broker, uav=args.uav, logger=log, password=auth.password,
                            tls_context=auth.tls_context) as reporter:
            await link.open()
            flight = Flight(searcher=flyer.searcher, grid=flyer.grid,
                            threshold_dbm=flyer.threshold_dbm, link=link, rss=rss,
                            reporter=reporter, options=options, logger=log,
                            log_path=out / "flight.jsonl", mission=mission,
                            home_moves=flyer.moves)

            def on_signal(signum: signal.Signals) -> None:
                # First SIGINT/SIGTERM: as an operator abort (land where it is); a second one,
                # or one before the search began, ends the process at once.
                if flight.state_name in ("searching", "failsafe", "armed") and \
                        not flight.signalled:
                    flight.signalled = True
                    log.warning("%s: aborting the search, landing (again to quit at once)",
                                signum.name)
                    reporter.commands.put_nowait("abort")
                elif main_task is not None:
                    main_task.cancel()

            for sig in (signal.SIGINT, signal.SIGTERM):
                loop.add_signal_handler(sig, on_signal, sig)
            result = await flight.run()
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.remove_signal_handler(sig)
        await link.close()
        rss.close()
        session.close()
    if rss.dropped:
        log.warning("%d RSS sample(s) were dropped: %s", rss.dropped, dict(rss.drops.by_reason))
    if any(link.wire.refused.values()):
        log.warning("MAVLink signing: dropped from the vehicle's link: %s", link.wire.refused)
    if mission is not None:
        from companion.flight.plot import plot_trajectory

        result.plot = str(plot_trajectory(
            out / "trajectory.png", mission=mission, grid=flyer.grid,
            trace_xy=flight.trace_xy, cells=result.cells, estimate_xy=result.estimate_xy,
            belief=flight.recorder.final_belief(), found_radius_m=mission.found_radius_m,
            home_xy=(result.battery or {}).get("home_xy"),
            title=f"{mission.name}: {result.outcome}, {result.steps} steps, "
                  f"{result.path_m:.1f} m ({args.backend} x {link.state.personality})"))
    return result, dict(link.wire.refused)


def _report(result: FlightResult, log: logging.Logger) -> None:
    s = result.summary()
    line = (f"companion fly: {result.outcome} ({result.reason}); {result.steps} steps, "
            f"{result.path_m:.1f} m, {result.wall_blocks} wall blocks, "
            f"search {result.search_wall_s:.1f} s wall")
    if result.estimate_xy is not None:
        rss = "no signal" if result.rss_dbm is None else f"{result.rss_dbm:.2f} dBm"
        line += (f"; victim near ({result.estimate_xy[0]:.2f}, {result.estimate_xy[1]:.2f}) "
                 f"at {rss}")
    elif result.path_xy:
        line += f"; ended at ({result.path_xy[-1][0]:.2f}, {result.path_xy[-1][1]:.2f})"
    if "latency_ms" in s:
        line += (f"; control latency median {s['latency_ms']['median']:.2f} ms, "
                 f"p99 {s['latency_ms']['p99']:.2f} ms")
    print(line, flush=True)
    for d in result.declarations if any(d["tx_id"] for d in result.declarations) else ():
        x, y = d["position"]
        print(f"  victim {d['tx_id']} found near ({x:.2f}, {y:.2f}) after {d['steps']} steps"
              f"{'' if d['final'] else ' (the search went on)'}", flush=True)
    for key in ("flight_log", "flight_mcap", "tlog", "plot"):
        if s.get(key):
            print(f"  {key}: {s[key]}", flush=True)
