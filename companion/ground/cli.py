"""`companion ground MISSION`: serve the rescue team's page (the plan, the drones, the belief,
the victims found, the operator's buttons) until stopped.

Exit status: 0 stopped (Ctrl-C or SIGTERM), 2 bad input (the message names the flag or file).
"""

from __future__ import annotations

import argparse
import asyncio
import logging
import os
import signal
import ssl
import sys
from pathlib import Path

from aiohttp import web

from companion.flight.mission_file import FlightMission, MissionFileError
from companion.flight.mqtt import BrokerUrl
from companion.flight.mqtt_auth import add_mqtt_auth_args, mqtt_auth
from companion.ground.auth import Logins
from companion.ground.bridge import MqttBridge
from companion.ground.plan import plan_json
from companion.ground.server import make_app
from companion.ground.view import GroundView
from sar_common.logs import configure_logging

__all__ = ["UI_PASSWORD_ENV", "ListenAddress", "configure", "run"]

UI_PASSWORD_ENV = "SAR_GROUND_PASSWORD"
DEFAULT_LISTEN = "127.0.0.1:8080"


class ListenAddress:
    """`HOST:PORT` the page is served on (port 0: any free port)."""

    def __init__(self, text: str) -> None:
        host, sep, port = text.rpartition(":")
        if not sep or not host or not port.isdigit() or not 0 <= int(port) <= 65535:
            raise ValueError(f"--listen: expected HOST:PORT, got {text!r}")
        self.host = host.strip("[]")
        self.port = int(port)


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of `companion ground`."""
    parser.add_argument("mission", help="mission YAML: the plan drawn (walls, doors, windows)")
    parser.add_argument("--mqtt", default="mqtt://127.0.0.1:1883",
                        help="the broker the drones report to (default mqtt://127.0.0.1:1883; "
                             "mqtts://USER@HOST:8883 with a password file)")
    parser.add_argument("--listen", default=DEFAULT_LISTEN, metavar="HOST:PORT",
                        help=f"where to serve the page (default {DEFAULT_LISTEN}; port 0: any)")
    add_mqtt_auth_args(parser)
    g = parser.add_argument_group("secure ground (--secure)")
    g.add_argument("--secure", action="store_true",
                   help="the page needs a login (--ui-password-file or $" + UI_PASSWORD_ENV +
                        "), and the broker must be TLS with a user and password")
    g.add_argument("--ui-user", default="operator", help="the page's user name (default operator)")
    g.add_argument("--ui-password-file", metavar="FILE",
                   help=f"the page's password: the first line of FILE (else ${UI_PASSWORD_ENV})")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")


def _ui_password(args: argparse.Namespace) -> str | None:
    if args.ui_password_file:
        try:
            lines = Path(args.ui_password_file).read_text().splitlines()
        except (OSError, UnicodeDecodeError) as exc:
            raise ValueError(f"--ui-password-file {args.ui_password_file}: cannot read it "
                             f"({exc})") from exc
        if not lines or not lines[0]:
            raise ValueError(f"--ui-password-file {args.ui_password_file}: the first line "
                             "is empty")
        return lines[0]
    return os.environ.get(UI_PASSWORD_ENV) or None


def run(args: argparse.Namespace) -> int:
    configure_logging("ground", logging.DEBUG if args.verbose else logging.INFO)
    log = logging.getLogger("companion.ground")
    try:
        mission = FlightMission.load(args.mission)
        url = BrokerUrl.parse(args.mqtt)
        auth = mqtt_auth(args, url)
        listen = ListenAddress(args.listen)
        logins = None
        if args.secure:
            password = _ui_password(args)
            if password is None:
                raise ValueError("--secure: the page needs a login: give --ui-password-file "
                                 f"FILE or set {UI_PASSWORD_ENV}")
            if not url.tls or url.username is None:
                raise ValueError(f"--secure: the broker URL {url} must be TLS with a user "
                                 "(mqtts://USER@HOST:8883) and its password")
            logins = Logins(args.ui_user, password)
    except (MissionFileError, ValueError) as exc:
        print(f"companion ground: {exc}", file=sys.stderr)
        return 2
    view = GroundView(found_radius_m=mission.found_radius_m)
    try:
        asyncio.run(_serve(plan_json(mission), view, url, auth.password, auth.tls_context,
                           listen, logins, log))
    except OSError as exc:
        print(f"companion ground: cannot serve on {args.listen}: {exc.strerror or exc}",
              file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        pass
    return 0


async def _serve(plan: dict[str, object], view: GroundView, url: BrokerUrl,
                 password: str | None, tls: ssl.SSLContext | None, listen: ListenAddress,
                 logins: Logins | None, log: logging.Logger) -> None:
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    async with MqttBridge(url=url, view=view, logger=log, password=password,
                          tls_context=tls) as bridge:
        app = make_app(plan=plan, bridge=bridge, logger=log, logins=logins)
        runner = web.AppRunner(app, access_log=None)
        await runner.setup()
        site = web.TCPSite(runner, listen.host, listen.port)
        await site.start()
        try:
            port = listen.port or _bound_port(runner)
            host = f"[{listen.host}]" if ":" in listen.host else listen.host
            print(f"companion ground: http://{host}:{port}/ (plan {plan['name']}, MQTT {url}"
                  f"{', login required' if logins else ''})", flush=True)
            await stop.wait()
        finally:
            await runner.cleanup()


def _bound_port(runner: web.AppRunner) -> int:
    for address in runner.addresses:
        if isinstance(address, tuple):
            return int(address[1])
    return 0
