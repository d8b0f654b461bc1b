"""docker-compose.yml (and docker-compose.secure.yml over it) without a Docker engine: they
parse, every service's command runs with `--help` here, every flag parses with the real
parsers, and the services agree on ports, Zenoh endpoints and keys, the drone id, the mission and
the policy the Dockerfile trains; services reach each other by name. `tests/docker` runs the
file for real."""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
from pathlib import Path
from urllib.parse import urlsplit

import pytest
import yaml
from testkit import REPO, console_script

COMPOSE = REPO / "docker-compose.yml"
SECURE = REPO / "docker-compose.secure.yml"
DOCKERFILE = REPO / "Dockerfile"
APP = "/app"
_VAR = re.compile(r"\$\{(\w+):-([^}]*)\}")


def interpolate(value: object) -> object:
    """Compose's `${VAR:-default}`, with the defaults (no variable set)."""
    if isinstance(value, str):
        return _VAR.sub(lambda m: m.group(2), value)
    if isinstance(value, list):
        return [interpolate(v) for v in value]
    if isinstance(value, dict):
        return {k: interpolate(v) for k, v in value.items()}
    return value


def merged(*files: Path) -> dict:
    """The files merged as compose does for these keys (command replaced, volumes added)."""
    out: dict = {}
    for f in files:
        data = interpolate(yaml.safe_load(f.read_text()))
        assert "name" not in data, f"{f.name}: docker-compose v1 refuses a top-level name"
        assert str(data["version"]).startswith("3")
        for svc, conf in data["services"].items():
            base = out.setdefault("services", {}).setdefault(svc, {})
            for key, value in conf.items():
                if key in ("volumes", "ports") and key in base:
                    base[key] = [*base[key], *value]
                else:
                    base[key] = value
    return out


@pytest.fixture(scope="module", params=["plain", "secure"])
def compose(request: pytest.FixtureRequest) -> dict:
    data = merged(COMPOSE) if request.param == "plain" else merged(COMPOSE, SECURE)
    assert set(data["services"]) == {"mosquitto", "rf-world", "autopilot", "companion",
                                     "ground"}
    return data


def local(path: str) -> Path:
    assert path.startswith(APP + "/"), path
    return REPO / path[len(APP) + 1:]


def parsed(compose: dict, service: str) -> argparse.Namespace:
    """The service's command parsed by the very parser of its CLI (unknown flags fail)."""
    cmd = compose["services"][service]["command"]
    parser = argparse.ArgumentParser(exit_on_error=False)
    if cmd[:2] == ["rf-world", "serve"]:
        from rf_world.serve import configure
        configure(parser)
        return parser.parse_args(cmd[2:])
    if cmd[0] == "fake-autopilot":
        from fake_autopilot.cli import build_parser
        return build_parser().parse_args(cmd[1:])
    if cmd[:2] == ["companion", "fly"]:
        from companion.flight.cli import configure
        configure(parser)
        return parser.parse_args(cmd[2:])
    if cmd[:2] == ["companion", "ground"]:
        from companion.ground.cli import configure as configure_ground
        configure_ground(parser)
        return parser.parse_args(cmd[2:])
    raise AssertionError(f"unexpected command {cmd}")


@pytest.mark.parametrize("service", ["rf-world", "autopilot", "companion", "ground"])
def test_every_command_runs_help_here(compose: dict, service: str) -> None:
    cmd = list(compose["services"][service]["command"])
    out = subprocess.run([console_script(cmd[0]), *cmd[1:], "--help"], capture_output=True,
                         text=True, timeout=60, cwd=REPO)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("usage:")


def test_mosquitto_command(compose: dict) -> None:
    svc = compose["services"]["mosquitto"]
    assert svc["image"].startswith("eclipse-mosquitto:2")
    assert svc["command"][0] == "mosquitto" and "1883:1883" in svc["ports"]   # the defaults
    exe = shutil.which("mosquitto") or "/usr/sbin/mosquitto"
    if not Path(exe).exists():
        pytest.skip("mosquitto not installed")
    out = subprocess.run([exe, "-h"], capture_output=True, text=True, timeout=10)
    assert "mosquitto version" in out.stdout + out.stderr


def test_services_agree(compose: dict) -> None:
    rf, ap, fly = (parsed(compose, s) for s in ("rf-world", "autopilot", "companion"))
    # One drone id, hence the same Zenoh keys sar/<uav>/sim/pose and sar/<uav>/rf/rss.
    assert rf.uav == ap.uav == fly.uav
    # One mission, present in the image (COPY missions) and in the repository.
    assert rf.mission == str(ap.mission) == fly.mission
    assert local(rf.mission).is_file()
    # Zenoh: rf-world listens, the others connect to that very address and port.
    (listen,) = rf.zenoh_listen
    proto, port = listen.split("/", 1)[0], listen.rsplit(":", 1)[1]
    for who in (ap, fly):
        (connect,) = who.zenoh_connect
        assert connect == f"{proto}/rf-world:{port}"
        assert who.zenoh_config == rf.zenoh_config or proto == "tls"
    # MAVLink: the autopilot sends to the companion by name, to the port it listens on.
    (link,) = ap.link
    out = urlsplit(link)
    into = urlsplit(fly.link)
    assert (out.scheme, into.scheme) == ("udpout", "udpin")
    assert out.hostname == "companion" and out.port == into.port
    # MQTT: the companion reports to the broker by name.
    mq = urlsplit(fly.mqtt)
    assert mq.hostname == "mosquitto" and mq.port in (1883, 8883)
    secure = proto == "tls"
    assert (mq.scheme == "mqtts") == secure and (ap.signing_key is not None) == secure
    if secure:   # the files `companion secure-files --for-compose` makes, where it puts them
        assert str(fly.signing_key) == str(ap.signing_key) == "/secure/mavlink.key"
        assert fly.backend == "pymavlink" and mq.username == "drone-uav1"
        for path in (rf.zenoh_config, ap.zenoh_config, fly.zenoh_config, fly.mqtt_ca,
                     fly.mqtt_password_file):
            assert path.startswith("/secure/")
    assert ap.personality in ("px4", "ardupilot") and fly.backend in ("mavsdk", "pymavlink")
    # The ground page: the same mission, the same broker, its own MQTT user, a login if secure.
    ground = parsed(compose, "ground")
    assert ground.mission == fly.mission
    gq = urlsplit(ground.mqtt)
    assert (gq.scheme, gq.hostname, gq.port) == (mq.scheme, mq.hostname, mq.port)
    assert ground.listen.rsplit(":", 1)[1] == "8080"
    assert "8080:8080" in compose["services"]["ground"]["ports"]
    assert ground.secure == secure
    if secure:
        assert gq.username == "ground" and ground.mqtt_ca == fly.mqtt_ca
        assert ground.mqtt_password_file == "/secure/mqtt-ground.password"
        assert ground.ui_password_file == "/secure/ground-page.password"


def test_dockerfile_builds_what_compose_runs(compose: dict) -> None:
    text = DOCKERFILE.read_text()
    assert re.search(r"^WORKDIR /app$", text, re.M)
    for src in re.findall(r"^COPY (\S+)", text, re.M):
        assert (REPO / src).exists(), f"Dockerfile copies {src}, which is not in the repo"
    fly = parsed(compose, "companion")
    trained = re.findall(r"companion train (\S+) --out (\S+)", text)
    assert (f"{fly.mission[len(APP) + 1:]}", fly.policy[len(APP) + 1:]) in trained
    for svc in ("rf-world", "autopilot", "companion", "ground"):
        assert compose["services"][svc]["build"] == "."
