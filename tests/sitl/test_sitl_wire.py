"""The emulator against the real thing: one MAVLink conversation (telemetry requests, bad
commands, GUIDED, arming, take-off, a position target, yaw by setpoint and by command, land)
held with a real ArduCopter SITL and with `fake-autopilot --personality ardupilot`, answer by
answer. The answers that differ are listed in `KNOWN_DIFFERENCES` with why; the test fails on
any other difference, and on a listed one that has gone away (so the list stays true).

`arducopter_answers.json` holds the real SITL's answers as recorded, so that the fake is held to
them on every run, with or without a SITL installed."""

from __future__ import annotations

import json
import selectors
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from sitl_support import Client, converse
from testkit import REPO, free_port

from companion.sil.ardupilot import ArduPilotSitl, SitlTelemetry

pytestmark = pytest.mark.timeout(300)

KNOWN_DIFFERENCES: dict[str, tuple[Any, Any, str]] = {}
"""answer name: (real SITL, fake-autopilot, why it is left so)."""


@pytest.fixture(scope="module")
def real_answers(real_sitl: tuple[ArduPilotSitl, SitlTelemetry]) -> Iterator[dict[str, Any]]:
    """The conversation with the real SITL, once its EKF gives a local position."""
    sitl, telemetry = real_sitl
    assert telemetry.ready.wait(150), sitl.child.text()[-2000:] if sitl.child else ""
    client = Client(sitl.ports.serial2)
    try:
        yield converse(client)
    finally:
        client.close()


def fake_answers(mission: Path, tmp: Path) -> dict[str, Any]:
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "fake_autopilot.cli", str(mission),
                             "--personality", "ardupilot", "--speed", "3", "--no-zenoh",
                             "--link", f"tcpin://127.0.0.1:{port}", "--tlog",
                             str(tmp / "fake.tlog")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO)
    try:
        _wait_ready(proc)
        client = Client(port)
        try:
            return converse(client)
        finally:
            client.close()
    finally:
        proc.terminate()
        proc.wait(10)


def _wait_ready(proc: subprocess.Popen[str], timeout_s: float = 20.0) -> dict[str, Any]:
    assert proc.stdout is not None
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.poll() is None:
        if sel.select(0.1):
            line = proc.stdout.readline()
            if line.startswith("fake-autopilot ready "):
                return dict(json.loads(line.split(" ", 2)[2]))
    raise AssertionError("fake-autopilot did not get ready")


RECORDED = Path(__file__).with_name("arducopter_answers.json")


def _differences(real: dict[str, Any], fake: dict[str, Any]) -> dict[str, tuple[Any, Any]]:
    real, fake = json.loads(json.dumps(real)), json.loads(json.dumps(fake))  # tuples as lists
    assert set(fake) == set(real)
    return {k: (real[k], fake[k]) for k in real if real[k] != fake[k]}


def test_the_fake_answers_as_the_recorded_sitl(plan_path: Path, tmp_path: Path) -> None:
    recorded = json.loads(RECORDED.read_text())["answers"]
    known = {k: tuple(json.loads(json.dumps(v[:2]))) for k, v in KNOWN_DIFFERENCES.items()}
    assert _differences(recorded, fake_answers(plan_path, tmp_path)) == known


def test_the_fake_answers_as_the_real_sitl(real_answers: dict[str, Any], plan_path: Path,
                                           tmp_path: Path) -> None:
    fake = fake_answers(plan_path, tmp_path)
    print(json.dumps({"real": real_answers, "fake": fake}, indent=1, default=str))
    known = {k: tuple(json.loads(json.dumps(v[:2]))) for k, v in KNOWN_DIFFERENCES.items()}
    assert _differences(real_answers, fake) == known
    # The recording is still what this SITL answers (else record it again from the print).
    assert _differences(json.loads(RECORDED.read_text())["answers"], real_answers) == {}
