"""`companion sil MISSION`: its arguments, and the run from start to clean stop."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path
from types import FrameType
from typing import Any

from companion.sil.ardupilot import SitlBinary, SitlError, SitlRun
from companion.sil.checks import problems
from companion.sil.policy_cache import policy_for, random_victims_policy_for
from companion.sil.stack import Child, Stack, find_mosquitto, free_port
from companion.sil.summary import print_summary
from companion.sil.watch import FlightProgress, PoseWatcher
from sar_common.sim import speed_problem

__all__ = ["configure", "run"]


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of `companion sil` (docs/DESIGN.md section 10)."""
    from companion.search.kinds import SEARCHER_KINDS

    parser.add_argument("mission", help="mission YAML file")
    parser.add_argument("--policy", help="trained policy: a cell policy (default: train one "
                                         "for the mission's victim, cached) or one trained "
                                         "over random victims (flown as the q searcher)")
    parser.add_argument("--searcher", metavar="KIND",
                        help="fly a searcher for an unknown victim (companion fly --searcher: "
                             f"{', '.join(SEARCHER_KINDS)}, or MODULE:FUNCTION)")
    parser.add_argument("--victim", metavar="[ID@]X,Y", action="append", default=None,
                        help="a true victim position (plan metres) rf-world serves, with an "
                             "optional id (ids phone-1, phone-2, ... where none is given); "
                             "repeatable, one per phone. The flight is judged on them: each "
                             "found within search.found_radius_m, else a false find (exit 1); "
                             "exit 0 only when every victim was found and no find was false")
    parser.add_argument("--speed", type=float, default=20.0,
                        help="simulated time runs K times faster than wall time (default 20)")
    parser.add_argument("--personality", choices=("px4", "ardupilot"), default="px4")
    parser.add_argument("--backend", choices=("mavsdk", "pymavlink"), default="mavsdk")
    parser.add_argument("--json", help="write the figures (docs/DESIGN.md section 9) as JSON here")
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
    parser.add_argument("--world-engine", choices=("fast", "sionna"), default="fast",
                        help="the propagation engine of rf-world serve's truth (sionna: Sionna "
                             "RT maps, the optional extra uav-rf-sar[sionna])")
    parser.add_argument("--ardupilot-sitl", metavar="PATH",
                        help="fly a real ArduCopter SITL binary instead of fake-autopilot "
                             "(real time unless --sitl-speedup; walls are not enforced, their "
                             "crossings are counted; companion/sil/ardupilot.py)")
    parser.add_argument("--sitl-speedup", type=float, default=1.0, metavar="K",
                        help="with --ardupilot-sitl: the SITL's own --speedup, simulated time "
                             "K times faster than wall time (default 1, real time; --speed is "
                             "fake-autopilot's)")
    parser.add_argument("--sitl-defaults", metavar="PARM",
                        help="with --ardupilot-sitl: the parameter defaults it boots with "
                             "(default: copter.parm next to the binary)")
    parser.add_argument("--px4-sitl", metavar="PATH",
                        help="a PX4 SITL: not supported yet (exit 2)")
    parser.add_argument("--ground", nargs="?", const="127.0.0.1:0", metavar="HOST:PORT",
                        help="also serve the ground page (companion ground) on HOST:PORT "
                             "(default 127.0.0.1 and a free port) and print its URL")
    parser.add_argument("--odometry-drift", type=float, default=0.0, metavar="PCT",
                        help="the autopilot's position estimate drifts by PCT %% of the distance "
                             "flown (fake-autopilot --odometry-drift; default 0)")
    parser.add_argument("--battery-s", type=float, default=None, metavar="S",
                        help="the autopilot's battery lasts S sim seconds from full to empty "
                             "(fake-autopilot --battery-endurance; default its 1200 s): the "
                             "companion returns home in time (companion fly "
                             "--battery-reserve-pct)")
    parser.add_argument("--fly-arg", action="append", default=[], metavar="ARG",
                        help="extra argument for companion fly (repeatable), e.g. "
                             "--fly-arg=--samples=3")


def found_refusal(mission: Any) -> str | None:
    """Why the search of `mission`'s victim cannot end (no position, or no free cell reaching
    the found threshold: `rf_world.require_found`), or None when it can."""
    from rf_world.errors import RfWorldError
    from rf_world.found import require_found
    from rf_world.maps import map_for

    try:
        require_found(mission, map_for(mission))
    except RfWorldError as exc:
        return str(exc)
    return None


def run(args: argparse.Namespace) -> int:
    from companion.policy import PolicyError
    from rf_world.errors import MissionError
    from rf_world.mission import load_mission
    from rf_world.victim_flags import with_victim_flags

    try:
        binary = _sitl_binary(args)  # first: a bad path is told before anything is loaded
    except SitlError as exc:
        print(f"companion sil: {exc}", file=sys.stderr)
        return 2
    try:
        mission = load_mission(args.mission)
        truth = with_victim_flags(mission, args.victim)
    except (MissionError, ValueError) as exc:
        print(f"companion sil: {exc}", file=sys.stderr)
        return 2
    bad = problems(args, truth)
    if bad:
        for problem in bad:
            print(f"companion sil: {problem}", file=sys.stderr)
        return 2
    ground = _ground_address(args)
    if isinstance(ground, int):
        return ground
    refusal = found_refusal(truth)
    if refusal is not None:
        print(f"companion sil: {refusal}", file=sys.stderr)
        return 2
    cache = Path(args.cache_dir) if args.cache_dir else \
        Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "uav-rf-sar"
    try:
        policy = _what_flies(args, mission, cache)
    except PolicyError as exc:
        print(f"companion sil: {exc}", file=sys.stderr)
        return 2
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    personality = "ardupilot" if binary else args.personality
    kind = "ardupilot-sitl" if binary else personality
    run_dir = Path(args.out) / f"{mission.name}-{kind}-{args.backend}-{stamp}"
    run_dir.mkdir(parents=True, exist_ok=True)
    stack = Stack(mission_path=Path(args.mission), policy_path=policy, run_dir=run_dir,
                  uav=args.uav, speed=args.sitl_speedup if binary else args.speed,
                  personality=personality,
                  backend=args.backend, mqtt=not args.no_mqtt, fly_args=list(args.fly_arg),
                  world_engine=args.world_engine, searcher=args.searcher,
                  victims=tuple(args.victim or ()),
                  ground=ground, odometry_drift=args.odometry_drift,
                  battery_s=args.battery_s)
    endpoints, observer = stack.zenoh_endpoints, None
    try:
        sitl = None if binary is None else SitlRun(binary, stack, origin_xy=mission.uav.start)
    except SitlError as exc:  # no free instance: ports taken by other SITLs
        print(f"companion sil: {exc}", file=sys.stderr)
        return 1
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
        code, wall_s = _fly(stack, watcher, args.timeout_s,
                            None if sitl is None else sitl.start_autopilot)
        stack.stop_all()  # first, so that the autopilot's closing statistics are in its log
        if sitl is not None:
            sitl.close()  # the .tlog complete; the flown path is the SITL's own positions
        code = print_summary(args, truth, stack, watcher if sitl is None else sitl.telemetry,
                             code, wall_s)
    except KeyboardInterrupt:
        print("\ncompanion sil: interrupted; stopping the stack", file=sys.stderr)
        code = 1
    except RuntimeError as exc:
        print(f"companion sil: {exc}", file=sys.stderr)
        code = 1
    finally:
        stack.stop_all()
        if sitl is not None:
            sitl.close()
        if watcher is not None:
            watcher.close()
        signal.signal(signal.SIGTERM, previous)
    return code


def _ground_address(args: argparse.Namespace) -> str | None | int:
    """`HOST:PORT` for `--ground` (a free port for port 0), None without it, or exit 2."""
    if args.ground is None:
        return None
    from companion.ground.cli import ListenAddress

    try:
        where = ListenAddress(args.ground)
    except ValueError as exc:
        print(f"companion sil: --ground: {exc}", file=sys.stderr)
        return 2
    if args.no_mqtt or find_mosquitto() is None:
        print("companion sil: --ground needs the MQTT broker (not with --no-mqtt; mosquitto "
              "must be installed)", file=sys.stderr)
        return 2
    return f"{where.host}:{where.port or free_port()}"


def _what_flies(args: argparse.Namespace, mission: Any, cache: Path) -> Path | None:
    """The policy file companion fly gets (None: the searcher alone); `PolicyError`.

    A searcher or a random-victims policy is checked by companion fly itself (exit 2 there);
    a cell policy is checked here against the mission file, or trained and cached for it."""
    from companion.flight.flyer import policy_victims

    if args.searcher is not None:
        return None if args.policy is None else Path(args.policy)
    if args.policy is not None and policy_victims(args.policy) == "random":
        return Path(args.policy)
    if args.policy is None and (args.victim or len(mission.victims) > 1):
        return random_victims_policy_for(mission, cache)
    return policy_for(mission, args.policy, cache)


def _sitl_binary(args: argparse.Namespace) -> SitlBinary | None:
    """The checked `SitlBinary` of `--ardupilot-sitl` (None: fake-autopilot); SitlError."""
    if args.px4_sitl is not None:
        raise SitlError(f"--px4-sitl {args.px4_sitl}: PX4 SITL is not supported yet (its "
                        "simulator, Gazebo or jMAVSim, is started apart; fly it by hand as the "
                        "README shows)")
    if args.ardupilot_sitl is None:
        if args.sitl_defaults is not None:
            raise SitlError("--sitl-defaults needs --ardupilot-sitl")
        if args.sitl_speedup != 1.0:
            raise SitlError("--sitl-speedup needs --ardupilot-sitl (fake-autopilot's is "
                            "--speed)")
        return None
    if args.secure:
        raise SitlError("--secure with --ardupilot-sitl: the SITL has no signing key set up")
    binary = SitlBinary.resolve(args.ardupilot_sitl, args.sitl_defaults)
    speedup = speed_problem(args.sitl_speedup)
    if speedup is not None:
        raise SitlError(f"--sitl-speedup {args.sitl_speedup:g}: {speedup}")
    return binary


def _fly(stack: Stack, watcher: PoseWatcher, timeout_s: float,
         start_autopilot: Callable[[], Child] | None = None) -> tuple[int, float]:
    """Start the stack (the autopilot: fake-autopilot, or `start_autopilot` returning once it
    is ready), fly, and return (the companion's exit code, wall seconds)."""
    cmds = stack.commands(find_mosquitto())
    print(f"companion sil: {stack.mission_path} ({stack.autopilot} {stack.personality} x "
          f"{stack.backend}, speed {stack.speed:g}); run directory {stack.run_dir}")
    link = stack.companion_link or f"udp 127.0.0.1:{stack.mavlink_port}"
    print(f"  Zenoh {stack.zenoh_endpoint}, MAVLink {link}, "
          + (f"MQTT 127.0.0.1:{stack.mqtt_port}" if "mosquitto" in cmds else
             "no MQTT broker (mosquitto not installed or --no-mqtt)"))
    if stack.secure is not None:
        from companion.secure.stack import describe
        print("\n".join(describe(stack.secure, backend=stack.backend,
                                  zenoh_endpoint=stack.zenoh_endpoint)), flush=True)
    if "mosquitto" in cmds:
        stack.start("mosquitto", cmds["mosquitto"])
    if "ground" in cmds:
        stack.start("ground", cmds["ground"])
        print(f"  ground page: http://{stack.ground}/ (log {stack.run_dir / 'ground.log'})",
              flush=True)
    rf = stack.start("rf-world", cmds["rf-world"])
    _wait(lambda: "rf-world" in watcher.alive, 60, "rf-world serve", rf)
    if start_autopilot is not None:
        ap = start_autopilot()
    else:
        ap = stack.start("autopilot", cmds["autopilot"])
        _wait(lambda: "fake-autopilot" in watcher.alive, 30, "fake-autopilot", ap)
    t0 = time.monotonic()
    fly = stack.start("companion", cmds["companion"])
    progress = FlightProgress(stack.run_dir, sys.stdout)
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
