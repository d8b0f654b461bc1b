"""`companion sil --secure`: the same four processes, with every link secured.

- MQTT: the broker listens on TLS only, with passwords and the ACL of `mosquitto`; the
  companion reports as `drone-<uav>` over `mqtts://`, and only `ground` may command;
- Zenoh: every endpoint is `tls/`, every process has its own certificate (mutual TLS) and its
  own Zenoh user and password (`--zenoh-config`), so a session without them cannot connect;
- MAVLink: both ends sign (MAVLink 2 signing) with the pymavlink backend; the mavsdk backend's
  binding cannot sign, so that pair flies unsigned and says so.

`secure_commands` rewrites the plain commands of `companion.sil.Stack.commands` (the flags it
knows: `--zenoh-connect`, `--zenoh-listen`, `--mqtt`) so that both stay one list of processes.
"""

from __future__ import annotations

import getpass
from pathlib import Path

from companion.flight.link import SIGNING_UNSUPPORTED
from companion.secure.files import SecureFiles

__all__ = ["describe", "prepare", "secure_commands", "secure_endpoints"]

_ZENOH_NAMES = {"rf-world": "rf-world", "autopilot": "autopilot", "companion": "companion"}


def prepare(run_dir: Path, *, uav: str, mqtt_port: int) -> SecureFiles:
    """Fresh secrets for one run, in `run_dir/secure` (owner-only)."""
    return SecureFiles.create(run_dir / "secure", uav=uav, hosts=("localhost", "127.0.0.1"),
                              mqtt_port=mqtt_port, run_as=getpass.getuser())


def secure_endpoints(endpoints: list[str]) -> list[str]:
    """The same Zenoh endpoints over TLS."""
    return [("tls/" + e[4:]) if e.startswith("tcp/") else e for e in endpoints]


def signs(backend: str) -> bool:
    return backend not in SIGNING_UNSUPPORTED


def secure_commands(cmds: dict[str, list[str]], files: SecureFiles, *, backend: str
                    ) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    for name, cmd in cmds.items():
        if name == "mosquitto":
            out[name] = [cmd[0], "-c", str(files.mosquitto_conf)]
            continue
        args: list[str] = []
        it = iter(cmd)
        for arg in it:
            args.append(arg)
            if arg in ("--zenoh-connect", "--zenoh-listen"):
                args.extend(secure_endpoints([next(it)]))
            elif arg == "--mqtt":
                next(it)
                args.append(files.mqtt_url("ground" if name == "ground" else "drone"))
        if name in _ZENOH_NAMES:
            args += ["--zenoh-config", str(files.zenoh_config(_ZENOH_NAMES[name]))]
        if name in ("autopilot", "companion") and signs(backend):
            args += ["--signing-key", str(files.mavlink_key)]
        if name == "companion":
            args += ["--mqtt-password-file", str(files.mqtt_password("drone")),
                     "--mqtt-ca", str(files.ca)]
        if name == "ground":
            args += ["--mqtt-password-file", str(files.mqtt_password("ground")),
                     "--mqtt-ca", str(files.ca), "--secure",
                     "--ui-password-file", str(files.page_password)]
        out[name] = args
    return out


def describe(files: SecureFiles, *, backend: str, zenoh_endpoint: str) -> list[str]:
    """What the ground needs to connect, as lines to print (paths of secrets, not secrets)."""
    g = files.ground_info()
    pw, ca = g["mqtt"]["password_file"], g["mqtt"]["ca"]
    lines = [
        f"  secured: throwaway CA and secrets in {files.dir} (owner-only)",
        f"  MQTT  {g['mqtt']['url']}  (TLS only, no anonymous clients; only "
        f"'{files.ground_user}' may publish sar/+/cmd)",
        f"        mosquitto_sub -h localhost -p {files.mqtt_port} --cafile {ca} "
        f"-u {files.ground_user} -P \"$(cat {pw})\" -t 'sar/{files.uav}/#' -v",
        f"        mosquitto_pub -h localhost -p {files.mqtt_port} --cafile {ca} "
        f"-u {files.ground_user} -P \"$(cat {pw})\" -t sar/{files.uav}/cmd -m abort",
        f"  ground page login: user {g['page']['user']}, password in "
        f"{g['page']['password_file']}",
        f"  Zenoh {secure_endpoints([zenoh_endpoint])[0]} with --zenoh-config "
        f"{g['zenoh']['config']} (mutual TLS + user/password)",
    ]
    if signs(backend):
        lines.append(f"  MAVLink 2 signing: on, key {files.mavlink_key}")
    else:
        lines.append(f"  MAVLink 2 signing: OFF for this pair: {SIGNING_UNSUPPORTED[backend]}")
    return lines
