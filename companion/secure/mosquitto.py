"""Mosquitto for a secured run: a TLS listener, a password file and an ACL.

Who may do what on the ground link (docs/DESIGN.md section 7 topics):
- the ground user reads everything under `sar/` and is the only one who may publish operator
  commands, `sar/+/cmd`;
- each drone's user may publish only its own `status`, `events` and `telemetry` and read only
  its own `cmd`;
- nobody else connects (`allow_anonymous false`), and only over TLS.

Passwords are hashed by Mosquitto's own `mosquitto_passwd -U` (Debian's `mosquitto` package
ships it), which rewrites a plain `user:password` file in place, so no password ever appears on
a command line.
"""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Mapping
from pathlib import Path

from companion.secure.pki import write_private

__all__ = ["MosquittoError", "acl", "broker_conf", "drone_user", "hash_password_file"]

GROUND_USER = "ground"
PASSWD_PATHS = ("/usr/bin/mosquitto_passwd", "/usr/local/bin/mosquitto_passwd")


class MosquittoError(RuntimeError):
    """Mosquitto's tools are missing or refused the files we made."""


def drone_user(uav: str) -> str:
    """The MQTT user name of drone `uav`."""
    return f"drone-{uav}"


def acl(uavs: tuple[str, ...], ground: str = GROUND_USER) -> str:
    """The ACL file (Mosquitto `acl_file` syntax) for the ground user and these drones."""
    lines = ["# Generated for one secured run. Anything not granted here is denied.",
             f"user {ground}", "topic read sar/#", "topic write sar/+/cmd", ""]
    for uav in uavs:
        lines += [f"user {drone_user(uav)}"]
        lines += [f"topic write sar/{uav}/{leaf}"
                  for leaf in ("status", "events", "telemetry", "belief")]
        lines += [f"topic read sar/{uav}/cmd", ""]
    return "\n".join(lines)


def hash_password_file(path: Path, users: Mapping[str, str]) -> Path:
    """Write `users` (name -> password) to `path` and hash it with `mosquitto_passwd -U`."""
    tool = shutil.which("mosquitto_passwd") or next(
        (p for p in PASSWD_PATHS if Path(p).exists()), None)
    if tool is None:
        raise MosquittoError("mosquitto_passwd not found (Debian: apt-get install mosquitto)")
    write_private(path, "".join(f"{u}:{p}\n" for u, p in users.items()).encode())
    done = subprocess.run([tool, "-U", str(path)], capture_output=True, text=True, timeout=30)
    if done.returncode != 0:
        path.unlink(missing_ok=True)
        raise MosquittoError(f"mosquitto_passwd -U failed: {done.stderr.strip()}")
    return path


def broker_conf(*, port: int, bind: str | None, ca: str, cert: str, key: str,
                password_file: str, acl_file: str, run_as: str | None) -> str:
    """mosquitto.conf: one TLS listener with passwords and the ACL, no anonymous access.

    `run_as`: Mosquitto's `user` (started as root it otherwise switches to `mosquitto`, which
    could not read the owner-only key files)."""
    listener = f"listener {port} {bind}" if bind else f"listener {port}"
    lines = [listener, "protocol mqtt", f"cafile {ca}", f"certfile {cert}", f"keyfile {key}",
             "tls_version tlsv1.2", "allow_anonymous false", f"password_file {password_file}",
             f"acl_file {acl_file}", "persistence false"]
    if run_as:
        lines.append(f"user {run_as}")
    return "\n".join(lines) + "\n"
