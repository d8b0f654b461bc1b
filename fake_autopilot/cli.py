"""`fake-autopilot MISSION [options]`: the command line (docs/DESIGN.md section 10).

Exit status: 0 after a clean stop (SIGINT/SIGTERM), 2 on bad input (mission file, link URL,
option value). One line `fake-autopilot ready {json}` goes to stdout once every link is bound;
logs go to stderr.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import logging
import sys
import time
from pathlib import Path

from fake_autopilot.config import DEFAULT_LINKS, AutopilotConfig, parse_link_url
from fake_autopilot.errors import FakeAutopilotError
from fake_autopilot.faults import Faults, parse_refusal
from rf_world.errors import MissionError
from rf_world.mission import load_mission
from sar_common.mav.signing import SigningKey, SigningKeyError
from sar_common.zenoh_security import ZenohConfigError

__all__ = ["main", "build_parser", "config_from_args"]


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="fake-autopilot",
        description="A lightweight MAVLink autopilot (PX4 or ArduPilot personality) with "
                    "multirotor kinematics that never flies through the mission's walls.")
    ap.add_argument("mission", type=Path, help="mission YAML (missions/*.yaml)")
    ap.add_argument("--personality", choices=("px4", "ardupilot"), default="px4",
                    help="behave like PX4 (default) or ArduCopter")
    ap.add_argument("--speed", type=float, default=1.0, metavar="K",
                    help="simulated time runs K times faster than wall time (default 1)")
    ap.add_argument("--link", action="append", default=None, metavar="URL",
                    help="MAVLink link, repeatable: udpout://HOST:PORT[?bind=PORT] (we send "
                         "first), udpin://HOST:PORT (we listen; port 0 = any), "
                         "tcpin://HOST:PORT (we listen and send to every connection, as "
                         "ArduPilot SITL's TCP ports do) or "
                         "tcp://HOST:PORT (we connect, again after a loss). Default: "
                         + " and ".join(DEFAULT_LINKS))
    ap.add_argument("--uav", default="uav1", help="UAV id in the Zenoh keys (default uav1)")
    try:
        from sar_common.zenoh import add_zenoh_args
        add_zenoh_args(ap)
    except ImportError:  # sar_common not installed: keep the flags anyway
        ap.add_argument("--zenoh-connect", action="append", default=[], metavar="ENDPOINT")
        ap.add_argument("--zenoh-listen", action="append", default=[], metavar="ENDPOINT")
        ap.add_argument("--zenoh-config", default=None, metavar="FILE")
    ap.add_argument("--no-zenoh", action="store_true",
                    help="do not open a Zenoh session (no pose, no liveliness token)")
    ap.add_argument("--tlog", default=None, metavar="PATH",
                    help="tlog of every frame sent and received (default "
                         "tlogs/fake-autopilot-<uav>-<UTC time>.tlog; 'none' disables)")
    ap.add_argument("--home-lat", type=float, default=None, metavar="DEG",
                    help="latitude of the take-off point (default: the personality's SITL)")
    ap.add_argument("--home-lon", type=float, default=None, metavar="DEG")
    ap.add_argument("--home-alt", type=float, default=None, metavar="M",
                    help="AMSL altitude of the floor at the take-off point")
    ap.add_argument("--slow-ekf", action="store_true",
                    help="ardupilot: emulate the recorded slow start (boot 2 s, home at 20 s, "
                         "position estimate and arming in GUIDED from 41.6 s, sim time)")
    ap.add_argument("--ardupilot-streams", action="store_true",
                    help="ardupilot: stream telemetry unprompted (the real one waits for "
                         "SET_MESSAGE_INTERVAL / REQUEST_DATA_STREAM)")
    ap.add_argument("--offboard-warmup", type=float, default=0.0, metavar="S",
                    help="px4: also require S wall seconds of > 2 Hz setpoints before OFFBOARD "
                         "(default 0: one setpoint within COM_OF_LOSS_T is enough, as in "
                         "PX4's OffboardChecks)")
    ap.add_argument("--offboard-loss-land", type=float, default=5.0, metavar="S",
                    help="px4: wall seconds of hold after setpoint loss before landing")
    ap.add_argument("--companion-timeout", type=float, default=3.0, metavar="S",
                    help="wall seconds without companion heartbeat before the failsafe")
    ap.add_argument("--companion-loss-action", choices=("land", "rtl", "hold", "off"),
                    default="land", help="companion heartbeat-loss failsafe (default land)")
    ap.add_argument("--battery-endurance", "--battery-s", type=float, default=1200.0,
                    metavar="S", dest="battery_endurance",
                    help="sim seconds from full to empty while armed (default 1200)")
    ap.add_argument("--battery-start", type=float, default=100.0, metavar="PCT")
    ap.add_argument("--max-speed", type=float, default=None, metavar="MPS",
                    help="horizontal speed limit (default: the mission's uav.speed_mps)")
    ap.add_argument("--physics-rate", type=float, default=100.0, metavar="HZ",
                    help="physics steps per simulated second (default 100)")
    ap.add_argument("--signing-key", type=Path, default=None, metavar="FILE",
                    help="MAVLink 2 signing with the 32-byte secret in FILE (raw, or 64 hex "
                         "digits): every frame sent is signed; unsigned, wrongly signed and "
                         "replayed frames are refused, counted (FAKE_SIG_* parameters) and "
                         "reported (one STATUSTEXT a second at most)")
    f = ap.add_argument_group("fault injection (for tests; see README)")
    f.add_argument("--fault-refuse", action="append", default=[], metavar="CMD[:N]",
                   help="refuse MAV_CMD CMD (PX4 DENIED, ArduPilot FAILED) the first N times, "
                        "always without N; repeatable")
    f.add_argument("--fault-no-auto-disarm", action="store_true",
                   help="never disarm by itself (after touchdown or before take-off)")
    f.add_argument("--fault-max-altitude", type=float, default=None, metavar="M",
                   help="climb no higher than M metres: a take-off never completes")
    f.add_argument("--fault-stuck-after", type=float, default=None, metavar="M",
                   help="stop moving horizontally for good after M metres flown")
    f.add_argument("--fault-position-lost-after", type=float, default=None, metavar="M",
                   help="stop sending LOCAL_POSITION_NED after M metres flown")
    ap.add_argument("--odometry-drift", type=float, default=0.0, metavar="PCT",
                    help="LOCAL_POSITION_NED from an estimate that drifts by PCT %% of the "
                         "distance flown (walls and the Zenoh pose keep the truth; default 0)")
    ap.add_argument("--yaw-drift", type=float, default=0.0, metavar="DEG_PER_MIN",
                    help="ATTITUDE's yaw estimate drifts at this rate (default 0)")
    ap.add_argument("--odometry-seed", type=int, default=0, metavar="N",
                    help="seed of the drift's random walk (default 0)")
    ap.add_argument("-v", "--verbose", action="store_true")
    return ap


def config_from_args(args: argparse.Namespace) -> AutopilotConfig:
    """Validate the parsed flags into an AutopilotConfig (raises FakeAutopilotError)."""
    links = tuple(parse_link_url(u) for u in (args.link or DEFAULT_LINKS))
    if args.tlog is None:
        stamp = time.strftime("%Y%m%d-%H%M%S", time.gmtime())
        tlog: Path | None = Path("tlogs") / f"fake-autopilot-{args.uav}-{stamp}.tlog"
    elif args.tlog.lower() == "none":
        tlog = None
    else:
        tlog = Path(args.tlog)
    return AutopilotConfig(
        personality=args.personality, speed=args.speed, links=links, uav=args.uav,
        zenoh=not args.no_zenoh, zenoh_connect=tuple(args.zenoh_connect),
        zenoh_listen=tuple(args.zenoh_listen), zenoh_config_file=_zenoh_file(args),
        tlog=tlog, home_lat_deg=args.home_lat,
        home_lon_deg=args.home_lon, home_alt_m=args.home_alt, slow_ekf=args.slow_ekf,
        ardupilot_streams=args.ardupilot_streams, offboard_warmup_s=args.offboard_warmup,
        offboard_loss_land_s=args.offboard_loss_land,
        companion_timeout_s=args.companion_timeout,
        companion_loss_action=args.companion_loss_action,
        battery_endurance_s=args.battery_endurance, battery_start_pct=args.battery_start,
        max_speed_mps=args.max_speed, physics_rate_hz=args.physics_rate,
        signing_key=SigningKey.load(args.signing_key) if args.signing_key else None,
        faults=Faults(refuse=tuple(parse_refusal(r) for r in args.fault_refuse),
                      no_auto_disarm=args.fault_no_auto_disarm,
                      max_altitude_m=args.fault_max_altitude,
                      stuck_after_m=args.fault_stuck_after,
                      position_lost_after_m=args.fault_position_lost_after),
        odometry_drift_pct=args.odometry_drift, yaw_drift_deg_per_min=args.yaw_drift,
        odometry_seed=args.odometry_seed)


def _zenoh_file(args: argparse.Namespace) -> Path | None:
    """`--zenoh-config`, checked now (a bad file is bad input, not a warning later)."""
    if not args.zenoh_config or args.no_zenoh:
        return None
    from sar_common.zenoh_security import load_config_file
    load_config_file(args.zenoh_config)
    return Path(args.zenoh_config)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="%(asctime)s fake-autopilot %(levelname)s %(message)s",
                        stream=sys.stderr)
    log = logging.getLogger("fake_autopilot")
    try:
        mission = load_mission(args.mission)
        config = config_from_args(args)
    except (MissionError, FakeAutopilotError, SigningKeyError, ZenohConfigError) as exc:
        print(f"fake-autopilot: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"fake-autopilot: error: {args.mission}: {exc}", file=sys.stderr)
        return 2

    from fake_autopilot.server import run

    def ready(info: dict[str, object]) -> None:
        print("fake-autopilot ready " + json.dumps(info), flush=True)

    try:
        asyncio.run(run(mission, config, log, ready))
    except OSError as exc:  # a port already taken, an address not available
        print(f"fake-autopilot: error: cannot open link: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
