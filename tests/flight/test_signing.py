"""MAVLink 2 signing on a live stack: a third process injects unsigned, wrongly signed and
replayed arm, disarm, land, mode and setpoint packets into a signed flight (to the autopilot's
ground-station port and to the socket it flies the companion from) and spoofs the vehicle toward
the companion. None may be obeyed: the autopilot refuses exactly what was injected, the
companion drops the spoofed telemetry, and the search finds the victim. Also: the mavsdk
backend refuses `--signing-key` (its binding offers no signing), and a signed flight survives an
autopilot restart (a new signing stream)."""

from __future__ import annotations

import json
import socket
import subprocess
from pathlib import Path
from typing import Any

import mavsdk
import pytest
from conftest import FP2
from flight_support import FLY_NO_RF_WORLD, FlightStack, wait_until
from mav_injector import captured
from testkit import PY, REPO, free_port

from sar_common.mav.signing import SigningKey

pytestmark = pytest.mark.timeout(240)
INJECTOR = Path(__file__).with_name("mav_injector.py")


def json_line(text: str, marker: str) -> dict[str, Any]:
    """The JSON object that follows `marker` on a line of a process's output."""
    return json.loads(text.rsplit(marker, 1)[1].splitlines()[0])


def companion_tlog(stack: FlightStack) -> Path | None:
    found = sorted(stack.out.glob("*/link.tlog"))
    return found[-1] if found else None


@pytest.mark.parametrize("personality", ["px4", "ardupilot"])
def test_injected_packets_during_a_signed_flight_are_all_refused(
        tmp_path: Path, policies: dict[str, Path], personality: str) -> None:
    key = SigningKey.generate().write(tmp_path / "mav.key")
    gcs = free_port(socket.SOCK_DGRAM)
    with FlightStack(tmp_path, mission=FP2, policy=policies["floorplan2"],
                     personality=personality, backend="pymavlink", signing_key=key,
                     ap_args=("--link", f"udpin://127.0.0.1:{gcs}")) as stack:
        assert stack.ap is not None and stack.fly is not None
        stack.wait_steps(3)
        ready = json_line(stack.ap.text(), "fake-autopilot ready ")
        assert ready["signing"]["key"] == SigningKey.load(key).fingerprint

        def replayable() -> bool:
            tlog = companion_tlog(stack)
            return tlog is not None and len(captured(tlog, (1, 191))) > 20
        wait_until(replayable, 60, "signed companion frames at least a second old")
        tlog = companion_tlog(stack)
        assert tlog is not None
        report = tmp_path / "injected.json"
        subprocess.run([PY, str(INJECTOR), "--to", f"127.0.0.1:{gcs}",
                        "--to", f"127.0.0.1:{ready['local_ports'][0]}",
                        "--spoof", f"127.0.0.1:{stack.mav}", "--key", str(key),
                        "--capture", str(tlog), "--out", str(report)],
                       check=True, cwd=REPO, timeout=60)
        sent = json.loads(report.read_text())
        code, summary = stack.result(180)
    assert code == 0, stack.fly.text()[-3000:]
    assert summary["outcome"] == "found"
    stats = json_line(stack.ap.text(), "stopped: ")
    # Every injected packet refused, for the reason it was made with; nothing else refused
    # (the companion's own frames all passed).
    assert stats["signing"]["refused"] == {k: sent[k] for k in
                                           ("unsigned", "bad_signature", "replay")}
    assert min(sent["unsigned"], sent["bad_signature"], sent["replay"]) >= 12
    # The spoofed vehicle frames never reached the companion's flight logic.
    assert summary["signing_refused"] == {"unsigned": sent["spoofed"], "bad_signature": 0,
                                          "replay": 0}


def test_signed_flight_survives_an_autopilot_restart(tmp_path: Path,
                                                     policies: dict[str, Path]) -> None:
    """The restarted autopilot is a new signing stream with newer timestamps: accepted."""
    key = SigningKey.generate().write(tmp_path / "mav.key")
    with FlightStack(tmp_path, mission=FP2, policy=policies["floorplan2"],
                     personality="ardupilot", backend="pymavlink", signing_key=key) as stack:
        assert stack.ap is not None
        stack.wait_steps(5)
        stack.ap.stop()
        stack.wait_event("failsafe", 20, reason="link_lost")
        stack.start_ap()
        stack.wait_event("failsafe", 60, reason="link_restored")
        code, summary = stack.result(180)
    assert code == 0 and summary["outcome"] == "found"
    assert summary["signing_refused"] == {"unsigned": 0, "bad_signature": 0, "replay": 0}


def test_mavsdk_backend_refuses_signing_clearly(tmp_path: Path,
                                                policies: dict[str, Path]) -> None:
    key = SigningKey.generate().write(tmp_path / "mav.key")
    out = subprocess.run([*FLY_NO_RF_WORLD, "--policy", str(policies["floorplan2"]),
                          "--backend", "mavsdk", "--signing-key", str(key)],
                         capture_output=True, text=True, cwd=REPO, timeout=60)
    assert out.returncode == 2
    assert "--signing-key" in out.stderr and "no MAVLink 2 signing" in out.stderr
    assert "Traceback" not in out.stderr


def test_the_mavsdk_binding_still_has_no_signing_api() -> None:
    """When a newer binding grows one, this fails: use it in link_mavsdk and drop the refusal."""
    names = [n for obj in (mavsdk.Mavsdk, mavsdk.Configuration) for n in dir(obj)
             if "sign" in n.lower()]
    assert names == []


def test_bad_signing_key_files_are_exit_2(tmp_path: Path, policies: dict[str, Path]) -> None:
    short = tmp_path / "short.key"
    short.write_bytes(b"0" * 10)
    out = subprocess.run([*FLY_NO_RF_WORLD, "--policy", str(policies["floorplan2"]),
                          "--backend", "pymavlink", "--signing-key", str(short)],
                         capture_output=True, text=True, cwd=REPO, timeout=60)
    assert out.returncode == 2 and "short.key" in out.stderr and "Traceback" not in out.stderr
    out = subprocess.run([PY, "-m", "fake_autopilot.cli", str(FP2), "--signing-key",
                          str(tmp_path / "none.key")], capture_output=True, text=True,
                         cwd=REPO, timeout=60)
    assert out.returncode == 2 and "none.key" in out.stderr and "Traceback" not in out.stderr
