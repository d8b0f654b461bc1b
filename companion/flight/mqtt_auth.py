"""The ground link's credentials: the MQTT password and the CA to check the broker with.

`companion fly --mqtt mqtts://USER@HOST:8883` takes the password from `--mqtt-password-file`
(the first line of the file) or else from the `SAR_MQTT_PASSWORD` environment variable, never
from the URL or the command line, and checks the broker's certificate against `--mqtt-ca FILE`
(default: the system's CAs). Nothing here logs the password.
"""

from __future__ import annotations

import argparse
import os
import ssl
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from companion.flight.mqtt import BrokerUrl

__all__ = ["PASSWORD_ENV", "MqttAuth", "add_mqtt_auth_args", "mqtt_auth"]

PASSWORD_ENV = "SAR_MQTT_PASSWORD"


def add_mqtt_auth_args(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("MQTT security (with --mqtt mqtts://USER@HOST:8883)")
    g.add_argument("--mqtt-password-file", metavar="FILE",
                   help=f"the MQTT user's password: the first line of FILE (else ${PASSWORD_ENV})")
    g.add_argument("--mqtt-ca", metavar="FILE",
                   help="CA certificate(s) (PEM) to check the broker's TLS certificate "
                        "(default: the system's)")


@dataclass(frozen=True)
class MqttAuth:
    """What `Reporter` needs besides the URL: the password and the TLS context."""

    password: str | None = field(default=None, repr=False)
    tls_context: ssl.SSLContext | None = None


def _password(args: argparse.Namespace, environ: Mapping[str, str]) -> str | None:
    if args.mqtt_password_file:
        path = Path(args.mqtt_password_file)
        try:
            lines = path.read_text().splitlines()
        except (OSError, UnicodeDecodeError) as exc:
            raise ValueError(f"--mqtt-password-file {path}: cannot read it ({exc})") from exc
        if not lines or not lines[0]:
            raise ValueError(f"--mqtt-password-file {path}: the first line is empty")
        return lines[0]
    return environ.get(PASSWORD_ENV) or None


def mqtt_auth(args: argparse.Namespace, url: BrokerUrl,
              environ: Mapping[str, str] = os.environ) -> MqttAuth:
    """Check the MQTT security flags against `url`; `ValueError` names the flag at fault."""
    password = _password(args, environ)
    if password is not None and url.username is None:
        raise ValueError(f"--mqtt {url}: a password was given but the URL names no user "
                         "(mqtts://USER@HOST:PORT)")
    if url.username is not None and password is None:
        raise ValueError(f"--mqtt {url}: no password for user {url.username!r}: give "
                         f"--mqtt-password-file FILE or set {PASSWORD_ENV}")
    if args.mqtt_ca and not url.tls:
        raise ValueError(f"--mqtt-ca: the broker URL {url} is not TLS (use mqtts://)")
    context = None
    if url.tls:
        try:
            context = ssl.create_default_context(cafile=args.mqtt_ca or None)
        except (OSError, ssl.SSLError) as exc:
            raise ValueError(f"--mqtt-ca {args.mqtt_ca}: not a readable PEM CA file "
                             f"({exc})") from exc
    return MqttAuth(password, context)
