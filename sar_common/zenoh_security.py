"""Zenoh's own security configuration: TLS (with mutual TLS) and user/password authentication.

Every process takes `--zenoh-config FILE`, a Zenoh JSON5 configuration file read by Zenoh
itself (`zenoh.Config.from_file`); the endpoints and mode the command line gives are set on
top of it. `secure_config` writes the part of such a file that secures a process: its TLS
certificate and key for both roles (listening and connecting, `enable_mtls`, so a peer without a
certificate from the run's CA cannot even finish the handshake) and its Zenoh user name and
password (`transport/auth/usrpwd`), checked by the side that holds the dictionary of users.
Endpoints must then be `tls/HOST:PORT`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import zenoh

__all__ = ["ZenohConfigError", "load_config_file", "secure_config", "write_config"]


class ZenohConfigError(ValueError):
    """A `--zenoh-config` file Zenoh cannot read: names the file and Zenoh's complaint."""

    def __init__(self, path: Path, problem: str) -> None:
        self.path = path
        self.problem = problem
        super().__init__(f"--zenoh-config {path}: {problem}")


def load_config_file(path: str | Path) -> zenoh.Config:
    """Zenoh's configuration from `path` (JSON5); raises `ZenohConfigError`."""
    p = Path(path)
    if not p.is_file():
        raise ZenohConfigError(p, "no such file")
    try:
        return zenoh.Config.from_file(str(p))
    except Exception as exc:  # noqa: BLE001 - zenoh raises its own ZError, not exported typed
        raise ZenohConfigError(p, str(exc).splitlines()[0] if str(exc) else repr(exc)) from exc


def secure_config(*, ca: Path, cert: Path, key: Path, user: str, password: str,
                  dictionary_file: Path | None) -> dict[str, Any]:
    """The `transport` section for one process: mutual TLS with the run's CA, and Zenoh
    user/password authentication (`dictionary_file`, lines `user:password`, on a process that
    accepts connections: it refuses every peer whose credentials are not in it)."""
    usrpwd: dict[str, Any] = {"user": user, "password": password}
    if dictionary_file is not None:
        usrpwd["dictionary_file"] = str(dictionary_file)
    return {"transport": {
        "link": {"tls": {
            "root_ca_certificate": str(ca),
            "listen_certificate": str(cert), "listen_private_key": str(key),
            "connect_certificate": str(cert), "connect_private_key": str(key),
            "enable_mtls": True, "verify_name_on_connect": True}},
        "auth": {"usrpwd": usrpwd}}}


def write_config(path: Path, config: dict[str, Any]) -> Path:
    """Write a Zenoh configuration file (JSON is valid JSON5), owner-readable only: it holds
    a password."""
    import os
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as f:
        json.dump(config, f, indent=2)
    return path
