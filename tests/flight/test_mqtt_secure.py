"""The ground link secured, against a real Mosquitto with the files `companion sil --secure`
makes: TLS only, no anonymous clients, passwords, and the ACL (only the ground may command;
a drone may publish only its own status, events and telemetry).

Denials are observed as the broker reports them to an MQTT 5 client (CONNACK and PUBACK
reason codes), and a denied publish is also shown not to reach a subscriber that does get the
allowed message sent right after it on the same connection."""

from __future__ import annotations

import asyncio
import getpass
import json
import logging
import ssl
import subprocess
import threading
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import aiomqtt
import paho.mqtt.client as paho
import pytest
from flight_support import MOSQUITTO, port_open
from testkit import free_port, wait_until, wait_until_async

from companion.flight.mqtt import BrokerUrl, Reporter
from companion.secure.files import SecureFiles

pytestmark = pytest.mark.timeout(60)
NOT_AUTHORIZED = 135


@pytest.fixture(scope="module")
def broker(tmp_path_factory: pytest.TempPathFactory) -> Iterator[SecureFiles]:
    files = SecureFiles.create(tmp_path_factory.mktemp("secure"), uav="uav1",
                               hosts=("localhost", "127.0.0.1"), mqtt_port=free_port(),
                               run_as=getpass.getuser())
    proc = subprocess.Popen([MOSQUITTO, "-c", str(files.mosquitto_conf)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        wait_until(lambda: port_open(files.mqtt_port) or proc.poll() is not None, 10,
                   "the secure mosquitto")
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        yield files
    finally:
        proc.terminate()
        proc.wait(5)


class Paho:
    """An MQTT 5 client that records CONNACK, PUBACK and SUBACK reason codes and messages."""

    def __init__(self, files: SecureFiles, user: str | None, password: str | None, *,
                 tls: bool = True) -> None:
        self.c = paho.Client(paho.CallbackAPIVersion.VERSION2,
                             client_id=f"t-{uuid.uuid4().hex[:8]}", protocol=paho.MQTTv5)
        if tls:
            self.c.tls_set(ca_certs=str(files.ca))
        if user is not None:
            self.c.username_pw_set(user, password)
        self.connack: Any = None
        self.acks: dict[int, Any] = {}
        self.granted: dict[int, list[Any]] = {}
        self.messages: list[tuple[str, bytes]] = []
        self.connected = threading.Event()
        self.c.on_connect = self._on_connect
        self.c.on_publish = lambda c, u, mid, rc, p: self.acks.__setitem__(mid, rc)
        self.c.on_subscribe = lambda c, u, mid, rcs, p: self.granted.__setitem__(mid, rcs)
        self.c.on_message = lambda c, u, m: self.messages.append((m.topic, m.payload))
        self.c.connect_async("localhost", files.mqtt_port)
        self.c.loop_start()

    def _on_connect(self, client: Any, userdata: Any, flags: Any, rc: Any, props: Any) -> None:
        self.connack = rc
        self.connected.set()

    def close(self) -> None:
        self.c.disconnect()
        self.c.loop_stop()

    def wait_connack(self) -> Any:
        assert self.connected.wait(10), "no CONNACK"
        return self.connack

    def publish(self, topic: str, payload: bytes) -> int:
        """Publish at QoS 1 and return the broker's PUBACK reason code (as an int)."""
        info = self.c.publish(topic, payload, qos=1)
        wait_until(lambda: info.mid in self.acks, 10, f"PUBACK of {topic}")
        return int(self.acks[info.mid].value)

    def subscribe(self, topic: str) -> None:
        _, mid = self.c.subscribe(topic, qos=1)
        wait_until(lambda: mid in self.granted, 10, f"SUBACK of {topic}")
        assert all(not rc.is_failure for rc in self.granted[mid]), self.granted[mid]


def password(files: SecureFiles, who: str) -> str:
    return files.mqtt_password(who).read_text().splitlines()[0]


def test_anonymous_and_wrong_password_are_refused(broker: SecureFiles) -> None:
    anonymous = Paho(broker, None, None)
    wrong = Paho(broker, broker.ground_user, "not-the-password")
    try:
        assert anonymous.wait_connack().is_failure
        assert int(anonymous.wait_connack().value) == NOT_AUTHORIZED
        assert wrong.wait_connack().is_failure
    finally:
        anonymous.close()
        wrong.close()


def test_plain_text_and_unknown_ca_do_not_connect(broker: SecureFiles) -> None:
    async def attempt(tls: ssl.SSLContext | None) -> None:
        async with aiomqtt.Client("localhost", broker.mqtt_port, username=broker.ground_user,
                                  password=password(broker, "ground"), tls_context=tls,
                                  timeout=5):
            pass
    with pytest.raises(aiomqtt.MqttError):
        asyncio.run(attempt(None))                       # no TLS on a TLS-only listener
    with pytest.raises(aiomqtt.MqttError):
        asyncio.run(attempt(ssl.create_default_context()))   # the system CAs do not know it


def test_only_the_ground_user_may_command(broker: SecureFiles) -> None:
    ground = Paho(broker, broker.ground_user, password(broker, "ground"))
    drone = Paho(broker, broker.drone_user, password(broker, "drone"))
    try:
        assert not ground.wait_connack().is_failure and not drone.wait_connack().is_failure
        ground.subscribe("sar/#")
        drone.subscribe("sar/uav1/cmd")
        # The drone user may not command (itself or another drone), nor speak for another.
        assert drone.publish("sar/uav1/cmd", b"abort") == NOT_AUTHORIZED
        assert drone.publish("sar/uav2/cmd", b"land") == NOT_AUTHORIZED
        assert drone.publish("sar/uav2/status", b"{}") == NOT_AUTHORIZED
        assert drone.publish("sar/uav1/status", b'{"marker": 1}') == 0
        wait_until(lambda: ("sar/uav1/status", b'{"marker": 1}') in ground.messages, 10,
                   "the drone's allowed status at the ground")
        assert not any(t.endswith("/cmd") for t, _ in ground.messages)
        # The ground may.
        assert ground.publish("sar/uav1/cmd", b"rtl") == 0
        wait_until(lambda: ("sar/uav1/cmd", b"rtl") in drone.messages, 10,
                   "the ground's command at the drone")
        assert drone.messages == [("sar/uav1/cmd", b"rtl")]
    finally:
        ground.close()
        drone.close()


async def test_reporter_over_tls_with_credentials(broker: SecureFiles) -> None:
    url = BrokerUrl.parse(broker.mqtt_url("drone"))
    assert url.tls and url.username == broker.drone_user
    ground = Paho(broker, broker.ground_user, password(broker, "ground"))
    try:
        ground.wait_connack()
        ground.subscribe("sar/uav1/#")
        async with Reporter(url=url, uav="uav1", logger=logging.getLogger("t"),
                            password=password(broker, "drone"),
                            tls_context=ssl.create_default_context(cafile=str(broker.ca))
                            ) as reporter:
            reporter.status("searching", steps=3)
            reporter.event("victim_found", steps=3)
            assert await reporter.flush(10)
            await wait_until_async(lambda: reporter.connected, 10, "the reporter connected")
            assert ground.publish("sar/uav1/cmd", b"land") == 0
            assert await asyncio.wait_for(reporter.commands.get(), 10) == "land"
        topics = [t for t, _ in ground.messages]
        assert "sar/uav1/status" in topics and "sar/uav1/events" in topics
        status = json.loads(dict(ground.messages)["sar/uav1/status"])
        assert status["state"] == "searching"
    finally:
        ground.close()


def test_reporter_refuses_contradictions() -> None:
    log = logging.getLogger("t")
    with pytest.raises(ValueError, match="without a user name"):
        Reporter(url=BrokerUrl.parse("mqtts://host"), uav="u", logger=log, password="x")
    with pytest.raises(ValueError, match="plain-text"):
        Reporter(url=BrokerUrl.parse("mqtt://u@host"), uav="u", logger=log,
                 tls_context=ssl.create_default_context())
    with pytest.raises(ValueError, match="no password in the URL"):
        BrokerUrl.parse("mqtts://u:secret@host")
    try:
        BrokerUrl.parse("mqtts://u:secret@host")
    except ValueError as exc:
        assert "secret" not in str(exc)
    assert str(BrokerUrl.parse("mqtts://ground@h")) == "mqtts://ground@h:8883"


@pytest.mark.parametrize(("args", "env", "needle"), [
    (("--mqtt", "mqtts://ground@localhost"), {}, "no password for user 'ground'"),
    (("--mqtt", "mqtts://localhost"), {"SAR_MQTT_PASSWORD": "s3cret-pw"}, "names no user"),
    (("--mqtt", "mqtt://ground@localhost", "--mqtt-ca", "ca.pem"),
     {"SAR_MQTT_PASSWORD": "s3cret-pw"}, "not TLS"),
    (("--mqtt", "mqtts://ground@localhost", "--mqtt-ca", "/nonexistent/ca.pem"),
     {"SAR_MQTT_PASSWORD": "s3cret-pw"}, "--mqtt-ca /nonexistent/ca.pem"),
    (("--mqtt", "mqtts://ground:s3cret-pw@localhost"), {}, "no password in the URL"),
    (("--mqtt", "mqtts://ground@localhost", "--mqtt-password-file", "/nonexistent/pw"), {},
     "--mqtt-password-file /nonexistent/pw"),
])
def test_fly_mqtt_flags_exit_2_without_leaking(policies: dict[str, Path],
                                               args: tuple[str, ...], env: dict[str, str],
                                               needle: str) -> None:
    import os

    from flight_support import FLY_NO_RF_WORLD, REPO
    out = subprocess.run([*FLY_NO_RF_WORLD, "--policy", str(policies["floorplan2"]), *args],
                         capture_output=True, text=True, cwd=REPO, timeout=60,
                         env={**os.environ, **env})
    assert out.returncode == 2, out.stderr
    assert needle in out.stderr and "Traceback" not in out.stderr
    assert "s3cret-pw" not in out.stderr + out.stdout


def test_secure_files_for_compose(tmp_path: Path) -> None:
    """`companion secure-files DIR --for-compose`: the files docker-compose.secure.yml mounts,
    secrets owner-only, paths as the containers see them, no secret on stdout."""
    from testkit import console_script
    d = tmp_path / "secure"
    out = subprocess.run([console_script("companion"), "secure-files", str(d), "--for-compose"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    info = json.loads(out.stdout)
    assert info["mqtt"]["url"] == "mqtts://ground@mosquitto:8883"
    for secret in ("mavlink.key", "mqtt-drone.password", "mqtt-ground.password",
                   "zenoh-users.txt", "broker.key", "rf-world.key", "zenoh-companion.json5"):
        assert (d / secret).stat().st_mode & 0o077 == 0, secret
        if secret.endswith("password"):
            assert (d / secret).read_text().strip() not in out.stdout
    conf = (d / "mosquitto.conf").read_text()
    assert "allow_anonymous false" in conf and "/secure/mqtt-acl" in conf
    zconf = json.loads((d / "zenoh-companion.json5").read_text())
    assert zconf["transport"]["link"]["tls"]["root_ca_certificate"] == "/secure/ca.pem"
    bad = subprocess.run([console_script("companion"), "secure-files", str(tmp_path / "x"),
                          "--mqtt-port", "0"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "--mqtt-port" in bad.stderr
