"""Zenoh secured with its own configuration (mutual TLS + user/password, the files
`companion sil --secure` makes): a session without the run's credentials cannot publish RSS that
reaches the companion (the spoofed receiver of issue 11 that declared the victim found 39.66 m
away).

Every attacker opens its session with `connect/exit_on_failure`, so `zenoh.open` itself says
whether the connection was accepted: it fails for each attacker and succeeds for the legitimate
sessions. The RSS the companion receives is then exactly the legitimate publisher's.
"""

from __future__ import annotations

import asyncio
import getpass
import json
import logging
import uuid
from pathlib import Path
from typing import Any

import pytest
import zenoh
from testkit import free_port, wait_until_async

from companion.flight.rss import RssInput
from companion.secure.files import SecureFiles
from sar_common.zenoh import RssSample, rss_key, zenoh_config
from sar_common.zenoh_security import ZenohConfigError, load_config_file, secure_config

pytestmark = pytest.mark.timeout(90)
LOG = logging.getLogger("test")


def sample(seq: int, dbm: float) -> bytes:
    return RssSample(t=float(seq), seq=seq, rss_dbm=dbm, frequency_hz=2.4e9, heading_deg=0.0,
                     antenna="directional").to_json()


def strict(conf: zenoh.Config) -> zenoh.Config:
    """`zenoh.open` fails unless the connect endpoint accepted us (within 3 s)."""
    conf.insert_json5("connect/exit_on_failure", "true")
    conf.insert_json5("connect/timeout_ms", "3000")
    return conf


def attackers(files: SecureFiles, port: int, tmp: Path) -> dict[str, zenoh.Config]:
    tls = [f"tls/127.0.0.1:{port}"]
    no_creds = zenoh_config(connect=tls)
    no_creds.insert_json5("transport/link/tls", json.dumps(
        {"root_ca_certificate": str(files.ca)}))          # trusts the CA, has no certificate
    # A certificate from the run's CA (stolen from another process) but a guessed password.
    stolen = secure_config(ca=files.ca, cert=files.dir / "ground.pem",
                           key=files.dir / "ground.key", user="ground", password="guess",
                           dictionary_file=None)
    guessed = tmp / "guessed.json5"
    guessed.write_text(json.dumps(stolen))
    # Right user and password (leaked) but no certificate of the run's CA.
    leaked = json.loads(files.zenoh_config("ground").read_text())
    tls_part = leaked["transport"]["link"]["tls"]
    for k in ("listen_certificate", "listen_private_key", "connect_certificate",
              "connect_private_key"):
        tls_part.pop(k)
    leaked_pw = tmp / "leaked.json5"
    leaked_pw.write_text(json.dumps(leaked))
    return {
        "plain tcp": zenoh_config(connect=[f"tcp/127.0.0.1:{port}"]),
        "tls, no credentials": no_creds,
        "run certificate, guessed password": zenoh_config(connect=tls, config_file=guessed),
        "password, no certificate": zenoh_config(connect=tls, config_file=leaked_pw),
    }


async def test_no_credentials_no_rss(tmp_path: Path) -> None:
    files = SecureFiles.create(tmp_path / "secure", uav="uav1",
                               hosts=("localhost", "127.0.0.1"), mqtt_port=free_port(),
                               run_as=getpass.getuser())
    port = free_port()
    key = rss_key(f"t{uuid.uuid4().hex[:6]}")
    receiver = zenoh.open(zenoh_config(listen=[f"tls/127.0.0.1:{port}"],
                                       config_file=files.zenoh_config("rf-world")))
    companion = zenoh.open(strict(zenoh_config(connect=[f"tls/127.0.0.1:{port}"],
                                               config_file=files.zenoh_config("companion"))))
    rss = RssInput(companion, key, loop=asyncio.get_running_loop(), logger=LOG)
    rss.start()
    opened: list[Any] = []
    refused: list[str] = []
    try:
        for name, conf in attackers(files, port, tmp_path).items():
            try:
                opened.append(zenoh.open(strict(conf)))
            except Exception:  # noqa: BLE001 - zenoh's ZError: the connection was refused
                refused.append(name)
                continue
            pub = opened[-1].declare_publisher(key)
            for i in range(20):     # the spoof: a loud reading after every pose
                pub.put(sample(1000 + i, -5.0))
        assert len(refused) == 4, f"an attacker got in; refused only {refused}"
        legit = receiver.declare_publisher(key)
        await wait_until_async(lambda: legit.matching_status.matching, 10, "the companion")
        for i in range(3):
            legit.put(sample(i, -60.0))
        await wait_until_async(lambda: rss.received == 3, 10, "the receiver's three samples")
        assert rss.latest is not None and rss.latest.sample.rss_dbm == -60.0
    finally:
        rss.close()
        for s in (*opened, companion, receiver):
            s.close()


def test_bad_zenoh_config_file_is_named(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json5"
    bad.write_text("{ transport: { link: 42 ")
    with pytest.raises(ZenohConfigError, match="bad.json5"):
        load_config_file(bad)
    with pytest.raises(ZenohConfigError, match="no such file"):
        load_config_file(tmp_path / "missing.json5")
