"""`companion sil missions/floorplan2.yaml --secure` finds the victim with both pairs, and
during the flight an anonymous `mosquitto_pub` to its broker is refused (issue 11's bar)."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest
from conftest import FP2
from flight_support import Proc
from testkit import console_script, wait_until

pytestmark = pytest.mark.timeout(300)
MOSQUITTO_PUB = shutil.which("mosquitto_pub")


def first(pattern: str, root: Path) -> Path | None:
    found = sorted(root.glob(pattern))
    return found[0] if found else None


@pytest.mark.skipif(MOSQUITTO_PUB is None, reason="mosquitto_pub not installed "
                    "(Debian: mosquitto-clients)")
@pytest.mark.parametrize(("personality", "backend"), [("px4", "mavsdk"),
                                                      ("ardupilot", "pymavlink")])
def test_secure_sil_finds_the_victim_and_refuses_anonymous(
        tmp_path: Path, policies: dict[str, Path], personality: str, backend: str) -> None:
    assert MOSQUITTO_PUB is not None
    out = tmp_path / "runs"
    sil = Proc([console_script("companion"), "sil", str(FP2), "--secure", "--policy",
                str(policies["floorplan2"]), "--personality", personality, "--backend", backend,
                "--speed", "5", "--out", str(out), "--json", str(tmp_path / "sil.json")],
               tmp_path / "sil.log")
    try:
        wait_until(lambda: first("*/secure/ground.json", out) is not None, 60,
                   "the secured run's ground.json")
        wait_until(lambda: first("*/*/flight.jsonl", out) is not None
                   and '"kind": "step"' in (first("*/*/flight.jsonl", out) or Path()).read_text()
                   or sil.proc.poll() is not None, 90, "the first search step")
        ground = json.loads((first("*/secure/ground.json", out) or Path()).read_text())
        port = ground["mqtt"]["url"].rsplit(":", 1)[1]
        attempts = {
            "anonymous over TLS": [MOSQUITTO_PUB, "-h", "localhost", "-p", port, "--cafile",
                                   ground["mqtt"]["ca"], "-t", "sar/uav1/cmd", "-m", "abort",
                                   "-q", "1"],
            "anonymous, plain text": [MOSQUITTO_PUB, "-h", "localhost", "-p", port, "-t",
                                      "sar/uav1/cmd", "-m", "land", "-q", "1"],
        }
        results = {name: subprocess.run(cmd, capture_output=True, text=True, timeout=30)
                   for name, cmd in attempts.items()}
        assert sil.proc.poll() is None, "the flight was over before the attempts"
        code = sil.wait(240)
    finally:
        sil.stop()
    for name, r in results.items():
        assert r.returncode != 0, (name, r.stdout, r.stderr)
    assert "not authori" in results["anonymous over TLS"].stderr.lower()
    assert code == 0, sil.text()[-3000:]
    summary = json.loads((tmp_path / "sil.json").read_text())
    run = summary["per_start"][0]
    assert run["outcome"] == "found" and run["failsafes"] == []
    assert summary["secure"]["mqtt"]["url"].startswith("mqtts://ground@")
