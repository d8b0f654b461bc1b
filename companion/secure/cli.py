"""`companion secure-files DIR`: the secrets and configuration files of a secured run, for
running the processes by hand or in containers (`docker-compose.secure.yml`).

`companion sil --secure` makes the same files by itself in its run directory.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from companion.secure.files import SecureFiles
from companion.secure.mosquitto import MosquittoError

__all__ = ["COMPOSE_HOSTS", "configure", "run"]

COMPOSE_HOSTS = ("mosquitto", "rf-world", "autopilot", "companion", "localhost", "127.0.0.1")


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("dir", help="directory for the files (created owner-only; replaced)")
    parser.add_argument("--uav", default="uav1", help="drone id (its MQTT user and topics)")
    parser.add_argument("--host", action="append", default=None, metavar="NAME",
                        help="a host name or address the certificates are valid for "
                             "(repeatable; default localhost and 127.0.0.1)")
    parser.add_argument("--mqtt-port", type=int, default=8883)
    parser.add_argument("--mqtt-host", default="localhost",
                        help="how the drone reaches the broker (in the MQTT URLs)")
    parser.add_argument("--mount", metavar="PATH",
                        help="write the paths inside the files as PATH/... (where a container "
                             "mounts DIR)")
    parser.add_argument("--for-compose", action="store_true",
                        help="for docker-compose.secure.yml: the service names as hosts, "
                             "mounted at /secure, broker mosquitto:8883 on every address, "
                             "run as root in its container")


def run(args: argparse.Namespace) -> int:
    hosts = tuple(args.host or ("localhost", "127.0.0.1"))
    mount: str | None = args.mount
    mqtt_host: str = args.mqtt_host
    bind: str | None = "127.0.0.1"
    run_as: str | None = None
    if args.for_compose:
        hosts = tuple(dict.fromkeys((*COMPOSE_HOSTS, *(args.host or ()))))
        mount, mqtt_host, bind, run_as = mount or "/secure", "mosquitto", None, "root"
    if not 0 < args.mqtt_port < 65536:
        print(f"companion secure-files: --mqtt-port {args.mqtt_port} out of range",
              file=sys.stderr)
        return 2
    try:
        files = SecureFiles.create(Path(args.dir), uav=args.uav, hosts=hosts,
                                   mqtt_port=args.mqtt_port, mqtt_host=mqtt_host,
                                   mqtt_bind=bind, run_as=run_as, mount=mount)
    except (OSError, MosquittoError) as exc:
        print(f"companion secure-files: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(files.ground_info(), indent=2))
    return 0
