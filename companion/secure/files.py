"""Every secret and configuration file of one secured run, made in one directory.

`SecureFiles.create(dir, ...)` makes, for drone `uav`:

- `ca.pem`: the throwaway CA's certificate (its key is never written);
- `broker.pem`, `broker.key`: Mosquitto's TLS certificate;
- `<process>.pem`, `<process>.key`: the Zenoh TLS certificate of each of rf-world, autopilot,
  companion, observer and ground;
- `zenoh-<process>.json5`: that process's Zenoh configuration (mutual TLS, its user and
  password, the users dictionary); `zenoh-users.txt`: the dictionary (`user:password` lines);
- `mavlink.key`: the 32-byte MAVLink 2 signing secret;
- `mosquitto.conf`, `mqtt-passwd`, `mqtt-acl`: the broker's configuration, hashed passwords,
  ACL; `mqtt-drone.password`, `mqtt-ground.password`: the drone's and the ground's passwords;
- `ground-page.password`: the login of the ground page (`companion ground --secure`, user
  `operator`), a secret of its own: the browser never gets the broker's password;
- `ground.json`: what the ground needs to connect (the paths of the secrets, not the secrets).

Secrets are owner-readable only. `mount` writes the paths inside the files as they will be seen
from elsewhere (a container that mounts `dir` at `mount`).
"""

from __future__ import annotations

import json
import secrets
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from companion.secure.mosquitto import (
    GROUND_USER,
    acl,
    broker_conf,
    drone_user,
    hash_password_file,
)
from companion.secure.pki import Authority, write_private
from sar_common.mav.signing import SigningKey
from sar_common.zenoh_security import secure_config, write_config

__all__ = ["PAGE_USER", "ZENOH_PROCESSES", "SecureFiles"]

PAGE_USER = "operator"
"""The ground page's user (`companion ground --ui-user`'s default)."""
ZENOH_PROCESSES = ("rf-world", "autopilot", "companion", "observer", "ground")


@dataclass(frozen=True)
class SecureFiles:
    """The files of one secured run (paths on this machine)."""

    dir: Path
    uav: str
    mqtt_port: int
    mqtt_host: str

    # -- paths ------------------------------------------------------------------------------
    @property
    def ca(self) -> Path:
        return self.dir / "ca.pem"

    @property
    def mavlink_key(self) -> Path:
        return self.dir / "mavlink.key"

    @property
    def mosquitto_conf(self) -> Path:
        return self.dir / "mosquitto.conf"

    def zenoh_config(self, process: str) -> Path:
        return self.dir / f"zenoh-{process}.json5"

    @property
    def page_password(self) -> Path:
        """The ground page's login password (user `PAGE_USER`)."""
        return self.dir / "ground-page.password"

    def mqtt_password(self, who: str) -> Path:
        """`who`: "drone" or "ground"."""
        return self.dir / f"mqtt-{who}.password"

    @property
    def drone_user(self) -> str:
        return drone_user(self.uav)

    @property
    def ground_user(self) -> str:
        return GROUND_USER

    def mqtt_url(self, who: str) -> str:
        user = self.drone_user if who == "drone" else self.ground_user
        return f"mqtts://{user}@{self.mqtt_host}:{self.mqtt_port}"

    # -- making them ------------------------------------------------------------------------
    @classmethod
    def create(cls, directory: Path, *, uav: str, hosts: tuple[str, ...], mqtt_port: int,
               mqtt_host: str = "localhost", mqtt_bind: str | None = "127.0.0.1",
               run_as: str | None = None, mount: str | None = None) -> SecureFiles:
        """Make a fresh CA, certificates for `hosts`, passwords, the signing key and every
        configuration file in `directory` (created owner-only)."""
        directory.mkdir(parents=True, exist_ok=True)
        directory.chmod(0o700)
        files = cls(directory, uav, mqtt_port, mqtt_host)

        def ref(name: str) -> str:
            return f"{mount.rstrip('/')}/{name}" if mount else str(directory / name)

        ca = Authority(directory)
        ca.issue("broker", hosts)
        zenoh_pw = {p: secrets.token_urlsafe(24) for p in ZENOH_PROCESSES}
        write_private(directory / "zenoh-users.txt",
                      "".join(f"{p}:{pw}\n" for p, pw in zenoh_pw.items()).encode())
        for process in ZENOH_PROCESSES:
            ca.issue(process, hosts)
            write_config(files.zenoh_config(process), secure_config(
                ca=Path(ref("ca.pem")), cert=Path(ref(f"{process}.pem")),
                key=Path(ref(f"{process}.key")), user=process, password=zenoh_pw[process],
                dictionary_file=Path(ref("zenoh-users.txt"))))
        SigningKey.generate().write(files.mavlink_key)
        mqtt_pw = {"drone": secrets.token_urlsafe(24), "ground": secrets.token_urlsafe(24)}
        for who, pw in mqtt_pw.items():
            write_private(files.mqtt_password(who), (pw + "\n").encode())
        write_private(files.page_password, (secrets.token_urlsafe(18) + "\n").encode())
        hash_password_file(directory / "mqtt-passwd",
                           {files.drone_user: mqtt_pw["drone"], GROUND_USER: mqtt_pw["ground"]})
        (directory / "mqtt-acl").write_text(acl((uav,)))
        files.mosquitto_conf.write_text(broker_conf(
            port=mqtt_port, bind=mqtt_bind, ca=ref("ca.pem"), cert=ref("broker.pem"),
            key=ref("broker.key"), password_file=ref("mqtt-passwd"), acl_file=ref("mqtt-acl"),
            run_as=run_as))
        (directory / "ground.json").write_text(json.dumps(files.ground_info(), indent=2))
        return files

    def ground_info(self) -> dict[str, Any]:
        """What the ground station needs to connect (paths of secrets, never the secrets)."""
        return {"mqtt": {"url": self.mqtt_url("ground"), "user": self.ground_user,
                         "password_file": str(self.mqtt_password("ground")),
                         "ca": str(self.ca)},
                "zenoh": {"config": str(self.zenoh_config("ground"))},
                "page": {"user": PAGE_USER, "password_file": str(self.page_password)},
                "mavlink": {"signing_key": str(self.mavlink_key)}}
